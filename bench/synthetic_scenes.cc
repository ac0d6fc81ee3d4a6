#include "bench/synthetic_scenes.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <string_view>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "bench/hard_objects.h"

namespace bench {
namespace {

constexpr int kModelLongSide = 400;
const cv::Size kSceneSize(640, 480);
constexpr int kMargin = 8;             // pixels kept between an object and the canvas border
constexpr double kBaseScale = 0.8;     // object scale when the condition varies something else
constexpr double kClutterScale = 0.4;  // "object small in busy background"
constexpr double kMultiScale = 0.45;   // start scale of each object in a multi-object scene
constexpr double kNoiseSigma = 2.0;    // gray levels: sensor noise, so no scene is noise-free
constexpr double kThresholdPx = 5;

constexpr std::array kScales = {0.33, 0.5, 0.75, 1.5, 2.0, 3.0};
constexpr std::array kGains = {0.5, 0.75, 1.5, 2.0};
constexpr std::array kOcclusions = {0.10, 0.25, 0.40, 0.50};
constexpr int kRotationStepDeg = 30;

// Quick mode keeps the hardest value of each family (plus an easy scale), on a small catalogue.
// Rotation 30 rather than 90: multiples of 90 degrees map the pixel grid onto itself.
constexpr int kQuickModels = 6;
constexpr int kQuickScenesPerCondition = 2;
constexpr std::array kQuickScales = {0.5, 3.0};
constexpr std::array kQuickGains = {2.0};
constexpr std::array kQuickOcclusions = {0.50};
constexpr std::array kQuickRotationsDeg = {30};

constexpr int kMultiScenes = 20;
constexpr int kNoObjectScenes = 40;

// Out-of-plane views: a 640x480 camera with an 800 px focal length (about 44 degrees across, a
// common webcam field of view), the object's longer side spanning 55 % of the image width when
// seen face-on.
constexpr std::array kTiltsDeg = {0, 10, 20, 30, 40, 50, 60, 70};
constexpr std::array kQuickTiltsDeg = {60};
constexpr double kTiltFocalPx = 800;
constexpr double kTiltFill = 0.55;
// Perspective views are rendered this many times finer, then area-averaged (see PastePerspective).
constexpr int kSupersample = 4;

// Low-texture objects: 4:3 like most catalogue pictures, longer side kModelLongSide.
const cv::Size kLowTextureSize(kModelLongSide, kModelLongSide * 3 / 4);
constexpr double kBlurSigma = 5;  // model px: leaves only shading and soft outlines of a photo
constexpr int kQuickLowTextureScenes = 2;

// Look-alike pairs: the share of B that is A, one per pair in turn (the largest share, the
// hardest case, first so quick mode has it).
constexpr std::array kSharedFractions = {0.75, 0.5, 0.25};
constexpr int kLookalikePairs = 6;
constexpr int kQuickLookalikePairs = 2;

// FNV-1a: a stable hash (std::hash is not) so a condition's scenes do not depend on which other
// conditions run or in which order.
uint32_t StableHash(std::string_view s) {
  uint32_t h = 2166136261u;
  for (unsigned char c : s) h = (h ^ c) * 16777619u;
  return h;
}

std::mt19937 SceneRng(uint32_t seed, std::string_view condition, int index) {
  std::seed_seq seq{seed, StableHash(condition), static_cast<uint32_t>(index)};
  return std::mt19937(seq);
}

double Uniform(std::mt19937& rng, double lo, double hi) {
  if (hi <= lo) return lo;
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

int UniformInt(std::mt19937& rng, int lo, int hi) {  // inclusive
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

cv::Mat Resize(const cv::Mat& src, cv::Size size) {
  cv::Mat out;
  const bool shrinking = size.width < src.cols || size.height < src.rows;
  cv::resize(src, out, size, 0, 0, shrinking ? cv::INTER_AREA : cv::INTER_CUBIC);
  return out;
}

// A random crop of a clutter picture, resized to `size`, as float gray levels.
cv::Mat ClutterPatch(const std::vector<cv::Mat>& clutter, cv::Size size, std::mt19937& rng) {
  const cv::Mat& src = clutter[UniformInt(rng, 0, static_cast<int>(clutter.size()) - 1)];
  // Zoom in or out a little so the same picture never repeats at one scale.
  const double zoom = Uniform(rng, 0.6, 1.6);
  double crop_w = size.width / zoom;
  double crop_h = size.height / zoom;
  const double fit = std::min({1.0, src.cols / crop_w, src.rows / crop_h});
  crop_w *= fit;
  crop_h *= fit;
  const int w = std::max(1, static_cast<int>(crop_w));
  const int h = std::max(1, static_cast<int>(crop_h));
  const int x = UniformInt(rng, 0, src.cols - w);
  const int y = UniformInt(rng, 0, src.rows - h);
  cv::Mat patch;
  Resize(src(cv::Rect(x, y, w, h)), size).convertTo(patch, CV_32F);
  return patch;
}

// A mosaic of `cells_lo`..`cells_hi` clutter crops per side with jittered seams: the seams add the
// strong corners real clutter has.
cv::Mat Mosaic(const std::vector<cv::Mat>& clutter, cv::Size size, int cells_lo, int cells_hi,
               std::mt19937& rng) {
  auto seams = [&](int length) {
    const int cells = UniformInt(rng, cells_lo, cells_hi);
    std::vector<int> cut = {0};
    for (int i = 1; i < cells; ++i) {
      const double nominal = static_cast<double>(length) * i / cells;
      cut.push_back(static_cast<int>(nominal + Uniform(rng, -0.15, 0.15) * length / cells));
    }
    cut.push_back(length);
    return cut;
  };
  const std::vector<int> xs = seams(size.width);
  const std::vector<int> ys = seams(size.height);
  cv::Mat canvas(size, CV_32F);
  for (size_t j = 0; j + 1 < ys.size(); ++j) {
    for (size_t i = 0; i + 1 < xs.size(); ++i) {
      const cv::Rect cell(xs[i], ys[j], xs[i + 1] - xs[i], ys[j + 1] - ys[j]);
      ClutterPatch(clutter, cell.size(), rng).copyTo(canvas(cell));
    }
  }
  return canvas;
}

// Model pixels -> a frame centred on the object: rotate by `degrees` (counter-clockwise on screen)
// and scale by `scale` about the model's centre.
cv::Matx33d Similarity(cv::Size model, double scale, double degrees) {
  const double a = degrees * std::numbers::pi / 180;
  const double c = std::cos(a) * scale;
  const double s = std::sin(a) * scale;
  const double cx = (model.width - 1) / 2.0;
  const double cy = (model.height - 1) / 2.0;
  // Image y points down, so a counter-clockwise turn on screen is [c s; -s c].
  return cv::Matx33d(c, s, -(c * cx + s * cy), -s, c, -(-s * cx + c * cy), 0, 0, 1);
}

// Model pixels -> the image of a pinhole camera looking at the model's plane turned by `tilt_deg`
// about the in-plane axis at `axis_deg` (screen angle), the model itself turned by `spin_deg` in
// its plane. H = K [r1 r2 t] S exactly: S centres and spins the model (units: model pixels), the
// plane sits at a depth where the model's longer side spans kTiltFill of the scene width at tilt 0,
// and K = diag(f, f, 1) (the principal point is a translation, which PlaceRandomly chooses).
cv::Matx33d TiltedView(cv::Size model, double tilt_deg, double axis_deg, double spin_deg) {
  const double f = kTiltFocalPx;
  const double depth = f * std::max(model.width, model.height) / (kTiltFill * kSceneSize.width);
  const double axis = axis_deg * std::numbers::pi / 180;
  const double tilt = tilt_deg * std::numbers::pi / 180;
  cv::Matx33d r;
  cv::Rodrigues(cv::Vec3d(std::cos(axis), std::sin(axis), 0) * tilt, r);
  const cv::Matx33d plane_to_camera(r(0, 0), r(0, 1), 0, r(1, 0), r(1, 1), 0, r(2, 0), r(2, 1),
                                    depth);
  const cv::Matx33d h =
      cv::Matx33d(f, 0, 0, 0, f, 0, 0, 0, 1) * plane_to_camera * Similarity(model, 1, spin_deg);
  return h * (1 / h(2, 2));
}

std::array<cv::Point2d, 4> ModelCorners(cv::Size model) {
  const double w = model.width - 1;
  const double h = model.height - 1;
  return {cv::Point2d(0, 0), cv::Point2d(w, 0), cv::Point2d(w, h), cv::Point2d(0, h)};
}

cv::Point2d Apply(const cv::Matx33d& h, cv::Point2d p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1);
  return {q[0] / q[2], q[1] / q[2]};
}

cv::Rect2d Bounds(const cv::Matx33d& h, cv::Size model) {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const cv::Point2d& c : ModelCorners(model)) {
    const cv::Point2d p = Apply(h, c);
    x0 = std::min(x0, p.x);
    y0 = std::min(y0, p.y);
    x1 = std::max(x1, p.x);
    y1 = std::max(y1, p.y);
  }
  return {x0, y0, x1 - x0, y1 - y0};
}

// The scene canvas: kSceneSize, or larger when the object would not fit (upscaling conditions).
cv::Size CanvasFor(const cv::Rect2d& bounds) {
  return {
      std::max(kSceneSize.width, static_cast<int>(std::ceil(bounds.width)) + 2 * kMargin + 1),
      std::max(kSceneSize.height, static_cast<int>(std::ceil(bounds.height)) + 2 * kMargin + 1)};
}

// Translates `shape` to a random position that keeps the whole object inside the canvas.
cv::Matx33d PlaceRandomly(const cv::Matx33d& shape, cv::Size model, cv::Size canvas,
                          std::mt19937& rng) {
  const cv::Rect2d b = Bounds(shape, model);
  const double tx = Uniform(rng, kMargin - b.x, canvas.width - kMargin - 1 - (b.x + b.width));
  const double ty = Uniform(rng, kMargin - b.y, canvas.height - kMargin - 1 - (b.y + b.height));
  return cv::Matx33d(1, 0, tx, 0, 1, ty, 0, 0, 1) * shape;
}

// Paste for a perspective `h`: it shrinks the model by different amounts in different places and
// directions (and its upper-left determinant is no scale once translated), so no single
// pre-resize anti-aliases it. The view is rendered kSupersample times finer and area-averaged
// down, as a camera integrates over its pixels; at 4x even a 70-degree tilt samples the model
// about once per model pixel.
cv::Mat PastePerspective(const cv::Mat& model, const cv::Matx33d& h, cv::Mat& scene) {
  const double s = kSupersample;
  // Scene pixel centres x -> fine pixel centres (x + 0.5) * s - 0.5, what the area resize undoes.
  const cv::Matx33d fine_h = cv::Matx33d(s, 0, 0.5 * s - 0.5, 0, s, 0.5 * s - 0.5, 0, 0, 1) * h;
  const cv::Size fine(scene.cols * kSupersample, scene.rows * kSupersample);
  cv::Mat src;
  model.convertTo(src, CV_32F);
  cv::Mat warped, alpha;
  cv::warpPerspective(src, warped, fine_h, fine, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  cv::warpPerspective(cv::Mat::ones(src.size(), CV_32F), alpha, fine_h, fine, cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, 0);
  cv::resize(warped, warped, scene.size(), 0, 0, cv::INTER_AREA);
  cv::resize(alpha, alpha, scene.size(), 0, 0, cv::INTER_AREA);
  cv::min(cv::max(alpha, 0.0), 1.0, alpha);
  scene = scene.mul(1.0 - alpha) + warped;  // premultiplied, as in Paste
  return alpha;
}

// Composites `model` warped by `h` onto `scene` (CV_32F) and returns the object's coverage (alpha).
// Shrinking is done by area averaging first, as a camera integrates over its pixels; warping alone
// would alias. The pre-resize is folded into the warp, so `h` stays exact.
cv::Mat Paste(const cv::Mat& model, const cv::Matx33d& h, cv::Mat& scene) {
  if (h(2, 0) != 0 || h(2, 1) != 0) return PastePerspective(model, h, scene);
  const double scale = std::sqrt(std::abs(h(0, 0) * h(1, 1) - h(0, 1) * h(1, 0)));
  cv::Mat src;
  model.convertTo(src, CV_32F);
  cv::Matx33d warp = h;
  if (scale < 1) {
    const cv::Size small(std::max(1, static_cast<int>(std::lround(model.cols * scale))),
                         std::max(1, static_cast<int>(std::lround(model.rows * scale))));
    cv::resize(src, src, small, 0, 0, cv::INTER_AREA);
    // cv::resize maps pixel centres x -> (x + 0.5) * s - 0.5.
    const double sx = static_cast<double>(small.width) / model.cols;
    const double sy = static_cast<double>(small.height) / model.rows;
    const cv::Matx33d resize_map(sx, 0, 0.5 * sx - 0.5, 0, sy, 0.5 * sy - 0.5, 0, 0, 1);
    warp = h * resize_map.inv();
  }
  // Upscaled views get bicubic interpolation, closer to what a camera nearer the object would see
  // than bilinear blur.
  const int interpolation = scale > 1.2 ? cv::INTER_CUBIC : cv::INTER_LINEAR;
  cv::Mat warped, alpha;
  cv::warpPerspective(src, warped, warp, scene.size(), interpolation, cv::BORDER_CONSTANT, 0);
  cv::warpPerspective(cv::Mat::ones(src.size(), CV_32F), alpha, warp, scene.size(), interpolation,
                      cv::BORDER_CONSTANT, 0);
  cv::min(cv::max(alpha, 0.0), 1.0, alpha);
  // The constant-0 border makes `warped` alpha-premultiplied already.
  scene = scene.mul(1.0 - alpha) + warped;
  return alpha;
}

// Global illumination gain, then sensor noise, then 8-bit saturation (clipping at 255).
cv::Mat Finish(const cv::Mat& scene, double gain, std::mt19937& rng) {
  cv::Mat noise(scene.size(), CV_32F);
  cv::RNG cv_rng(rng());
  cv_rng.fill(noise, cv::RNG::NORMAL, 0, kNoiseSigma);
  cv::Mat gray;
  cv::Mat(scene * gain + noise).convertTo(gray, CV_8U);
  return gray;
}

// Covers `fraction` of the object's area (alpha mass) with a clutter band entering from a random
// side. Returns the fraction actually covered.
double Occlude(const cv::Mat& alpha, double fraction, const std::vector<cv::Mat>& clutter,
               cv::Mat& scene, std::mt19937& rng) {
  cv::Mat col_sums, row_sums;
  cv::reduce(alpha, col_sums, 0, cv::REDUCE_SUM, CV_64F);
  cv::reduce(alpha, row_sums, 1, cv::REDUCE_SUM, CV_64F);
  const double total = cv::sum(alpha)[0];
  const int side = UniformInt(rng, 0, 3);  // 0 left, 1 right, 2 top, 3 bottom
  const bool horizontal = side < 2;
  const cv::Mat sums = horizontal ? col_sums.reshape(1, 1) : row_sums.reshape(1, 1);
  const int n = sums.cols;
  const bool from_start = side == 0 || side == 2;
  // The object's extent along the band axis.
  int first = 0, last = n - 1;
  while (first < n && sums.at<double>(first) <= 0) ++first;
  while (last >= 0 && sums.at<double>(last) <= 0) --last;
  double covered = 0;
  int edge = from_start ? first : last;
  while (covered < fraction * total && edge >= first && edge <= last) {
    covered += sums.at<double>(edge);
    edge += from_start ? 1 : -1;
  }
  // The band spans the object's full extent across the other axis.
  cv::Rect band;
  const cv::Rect object = cv::boundingRect(alpha > 0);
  if (horizontal) {
    const int x0 = from_start ? first : edge + 1;
    const int x1 = from_start ? edge : last + 1;
    band = cv::Rect(x0, object.y, x1 - x0, object.height);
  } else {
    const int y0 = from_start ? first : edge + 1;
    const int y1 = from_start ? edge : last + 1;
    band = cv::Rect(object.x, y0, object.width, y1 - y0);
  }
  band &= cv::Rect(0, 0, scene.cols, scene.rows);
  if (band.area() == 0) return 0;
  ClutterPatch(clutter, band.size(), rng).copyTo(scene(band));
  return cv::sum(alpha(band))[0] / total;
}

class Generator {
 public:
  Generator(const SyntheticOptions& options, std::vector<ModelImage> models,
            std::vector<cv::Mat> clutter)
      : options_(options), models_(std::move(models)), clutter_(std::move(clutter)) {}

  // One object alone: its shape (rotation and scale) is given, its position random.
  Scene Single(const std::string& condition, int index, double scale, double degrees, double gain,
               double occlusion, int cells_lo, int cells_hi) {
    std::mt19937 rng = SceneRng(options_.seed, condition, index);
    const int m = index % static_cast<int>(models_.size());
    const cv::Matx33d shape = Similarity(models_[m].gray.size(), scale, degrees);
    return Place(condition, m, shape, gain, occlusion, cells_lo, cells_hi, rng);
  }

  // Object `index` (modulo the catalogue) seen from a camera tilted by `degrees` about a random
  // axis, the object turned at random in its plane.
  Scene Tilted(const std::string& condition, int index, double degrees) {
    std::mt19937 rng = SceneRng(options_.seed, condition, index);
    const int m = index % static_cast<int>(models_.size());
    const double axis = Uniform(rng, 0, 360);
    const double spin = Uniform(rng, 0, 360);
    return Place(condition, m, TiltedView(models_[m].gray.size(), degrees, axis, spin), 1, 0, 2, 3,
                 rng);
  }

  // Model `m` at kBaseScale, turned at random, in ordinary clutter.
  Scene Turned(const std::string& condition, int index, int m) {
    std::mt19937 rng = SceneRng(options_.seed, condition, index);
    const double degrees = Uniform(rng, 0, 360);
    return Place(condition, m, Similarity(models_[m].gray.size(), kBaseScale, degrees), 1, 0, 2, 3,
                 rng);
  }

  // Several distinct catalogue objects, randomly turned, with non-overlapping bounding boxes.
  Scene Multi(const std::string& condition, int index, int count) {
    std::mt19937 rng = SceneRng(options_.seed, condition, index);
    std::vector<int> ids(models_.size());
    for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
    std::shuffle(ids.begin(), ids.end(), rng);
    ids.resize(count);
    std::vector<PlacedObject> placed;
    // Shrink the objects until they all fit; 0.45 almost always does at first try.
    for (double scale = kMultiScale; placed.size() < ids.size(); scale *= 0.9) {
      placed.clear();
      std::vector<cv::Rect2d> taken;
      for (int m : ids) {
        const cv::Size size = models_[m].gray.size();
        const cv::Matx33d shape = Similarity(size, scale, Uniform(rng, 0, 360));
        bool fitted = false;
        for (int attempt = 0; attempt < 200 && !fitted; ++attempt) {
          const cv::Matx33d h = PlaceRandomly(shape, size, kSceneSize, rng);
          const cv::Rect2d b = Bounds(h, size);
          const cv::Rect2d padded(b.x - kMargin, b.y - kMargin, b.width + 2 * kMargin,
                                  b.height + 2 * kMargin);
          fitted = std::none_of(taken.begin(), taken.end(),
                                [&](const cv::Rect2d& t) { return (t & padded).area() > 0; });
          if (fitted) {
            taken.push_back(padded);
            placed.push_back({m, h});
          }
        }
        if (!fitted) break;
      }
    }
    cv::Mat scene = Mosaic(clutter_, kSceneSize, 2, 3, rng);
    std::string name = absl::StrCat(condition, "/");
    for (const PlacedObject& p : placed) {
      Paste(models_[p.model].gray, p.homography, scene);
      name += absl::StrCat(p.model == placed.front().model ? "" : "+", models_[p.model].name);
    }
    return {condition, name, Finish(scene, 1.0, rng), std::move(placed)};
  }

  Scene Empty(const std::string& condition, int index) {
    std::mt19937 rng = SceneRng(options_.seed, condition, index);
    cv::Mat scene = Mosaic(clutter_, kSceneSize, 2, 4, rng);
    return {condition, absl::StrCat(condition, "/", index), Finish(scene, 1.0, rng), {}};
  }

  std::vector<ModelImage> TakeModels() { return std::move(models_); }

 private:
  // Model `m` with `shape` (model pixels -> a frame about the object) at a random position.
  Scene Place(const std::string& condition, int m, const cv::Matx33d& shape, double gain,
              double occlusion, int cells_lo, int cells_hi, std::mt19937& rng) {
    const cv::Mat& model = models_[m].gray;
    const cv::Size canvas = CanvasFor(Bounds(shape, model.size()));
    const cv::Matx33d h = PlaceRandomly(shape, model.size(), canvas, rng);
    cv::Mat scene = Mosaic(clutter_, canvas, cells_lo, cells_hi, rng);
    const cv::Mat alpha = Paste(model, h, scene);
    std::string name = absl::StrCat(condition, "/", models_[m].name);
    if (occlusion > 0) {
      const double covered = Occlude(alpha, occlusion, clutter_, scene, rng);
      name += absl::StrFormat(" (%.1f%% covered)", 100 * covered);
    }
    return {condition, name, Finish(scene, gain, rng), {{m, h}}};
  }

  SyntheticOptions options_;
  std::vector<ModelImage> models_;
  std::vector<cv::Mat> clutter_;
};

std::string Trim(double v) { return absl::StrFormat("%g", v); }

// An opencv-doc picture as a model: gray, its longer side kModelLongSide, named by its stem.
absl::StatusOr<ModelImage> LoadModel(const SyntheticOptions& options, const std::string& file) {
  absl::StatusOr<cv::Mat> gray = ReadGray(options.opencv_data / file);
  if (!gray.ok()) return gray.status();
  const double f = static_cast<double>(kModelLongSide) / std::max(gray->cols, gray->rows);
  const cv::Size size(static_cast<int>(std::lround(gray->cols * f)),
                      static_cast<int>(std::lround(gray->rows * f)));
  return ModelImage{std::filesystem::path(file).stem().string(), Resize(*gray, size)};
}

// The synthetic catalogue (kQuickModels of it in quick mode).
absl::StatusOr<std::vector<ModelImage>> LoadCatalogue(const SyntheticOptions& options) {
  std::vector<ModelImage> models;
  for (int i = 0; i < SyntheticCatalogueSize(options); ++i) {
    absl::StatusOr<ModelImage> model = LoadModel(options, CatalogueImageNames()[i]);
    if (!model.ok()) return model.status();
    model->split = i % 2 == 0 ? kTuningSplit : kTestSplit;
    models.push_back(*std::move(model));
  }
  return models;
}

absl::StatusOr<std::vector<cv::Mat>> LoadClutter(const SyntheticOptions& options) {
  std::vector<cv::Mat> clutter;
  for (const std::string& file : ClutterImageNames()) {
    absl::StatusOr<cv::Mat> gray = ReadGray(options.opencv_data / file);
    if (!gray.ok()) return gray.status();
    clutter.push_back(*std::move(gray));
  }
  return clutter;
}

}  // namespace

const std::vector<std::string>& CatalogueImageNames() {
  static const std::vector<std::string> names = {
      "graf1.png",        "box.png",         "baboon.jpg",       "fruits.jpg",
      "building.jpg",     "butterfly.jpg",   "home.jpg",         "messi5.jpg",
      "starry_night.jpg", "aero1.jpg",       "board.jpg",        "HappyFish.jpg",
      "leuvenA.jpg",      "chicky_512.png",  "squirrel_cls.jpg", "aloeL.jpg",
      "rubberwhale1.png", "basketball1.png", "sudoku.png",       "ml.png"};
  return names;
}

int SyntheticCatalogueSize(const SyntheticOptions& options) {
  return options.quick ? kQuickModels : static_cast<int>(CatalogueImageNames().size());
}

const std::vector<std::string>& ClutterImageNames() {
  static const std::vector<std::string> names = {
      "pic2.png",
      "pic4.png",
      "pic5.png",
      "digits.png",
      "imageTextN.png",
      "imageTextR.png",
      "cards.png",
      "ellipses.jpg",
      "Blender_Suzanne1.jpg",
      "Blender_Suzanne2.jpg",
      "detect_blob.png",
      "licenseplate_motion.jpg",
      "smarties.png",
      "left01.jpg",
      "left07.jpg",
      "text_motion.jpg",
      "ela_original.jpg",
      "stuff.jpg",
      "orange.jpg",
      "apple.jpg",
      "pca_test1.jpg",
      "notes.png",
  };
  return names;
}

const std::vector<std::string>& BlurredImageNames() {
  static const std::vector<std::string> names = {"blox.jpg", "left.jpg"};
  return names;
}

absl::StatusOr<Suite> MakeSyntheticSuite(const SyntheticOptions& options) {
  absl::StatusOr<std::vector<ModelImage>> models = LoadCatalogue(options);
  if (!models.ok()) return models.status();
  absl::StatusOr<std::vector<cv::Mat>> clutter = LoadClutter(options);
  if (!clutter.ok()) return clutter.status();

  Suite suite;
  suite.name = "synthetic";
  suite.threshold_px = kThresholdPx;
  const int n = static_cast<int>(models->size());
  Generator gen(options, *std::move(models), *std::move(clutter));
  const int per_condition = options.quick ? kQuickScenesPerCondition : n;
  auto singles = [&](const std::string& condition, double scale, double degrees, double gain,
                     double occlusion, int cells_lo, int cells_hi) {
    for (int i = 0; i < per_condition; ++i) {
      suite.scenes.push_back(
          gen.Single(condition, i, scale, degrees, gain, occlusion, cells_lo, cells_hi));
    }
  };

  const std::vector<double> scales =
      options.quick ? std::vector<double>(kQuickScales.begin(), kQuickScales.end())
                    : std::vector<double>(kScales.begin(), kScales.end());
  for (double s : scales) singles("scale_" + Trim(s), s, 0, 1, 0, 2, 3);

  std::vector<int> rotations;
  if (options.quick) {
    rotations.assign(kQuickRotationsDeg.begin(), kQuickRotationsDeg.end());
  } else {
    for (int d = 0; d < 360; d += kRotationStepDeg) rotations.push_back(d);
  }
  for (int d : rotations) singles(absl::StrCat("rotation_", d), kBaseScale, d, 1, 0, 2, 3);

  const std::vector<int> tilts =
      options.quick ? std::vector<int>(kQuickTiltsDeg.begin(), kQuickTiltsDeg.end())
                    : std::vector<int>(kTiltsDeg.begin(), kTiltsDeg.end());
  for (int d : tilts) {
    const std::string condition = absl::StrCat("tilt_", d);
    for (int i = 0; i < per_condition; ++i) suite.scenes.push_back(gen.Tilted(condition, i, d));
  }

  const std::vector<double> gains =
      options.quick ? std::vector<double>(kQuickGains.begin(), kQuickGains.end())
                    : std::vector<double>(kGains.begin(), kGains.end());
  for (double g : gains) singles("illumination_" + Trim(g), kBaseScale, 0, g, 0, 2, 3);

  const std::vector<double> occlusions =
      options.quick ? std::vector<double>(kQuickOcclusions.begin(), kQuickOcclusions.end())
                    : std::vector<double>(kOcclusions.begin(), kOcclusions.end());
  for (double o : occlusions) {
    singles(absl::StrCat("occlusion_", std::lround(100 * o)), kBaseScale, 0, 1, o, 2, 3);
  }

  // Clutter: a small object, turned at random, among many more, smaller background cells.
  for (int i = 0; i < per_condition; ++i) {
    std::mt19937 turn = SceneRng(options.seed, "clutter-angle", i);
    suite.scenes.push_back(
        gen.Single("clutter", i, kClutterScale, Uniform(turn, 0, 360), 1, 0, 4, 6));
  }

  const int multi = options.quick ? kQuickScenesPerCondition : kMultiScenes;
  for (int i = 0; i < multi; ++i) suite.scenes.push_back(gen.Multi("multi_object", i, 2 + i % 2));

  const int empty = options.quick ? kQuickScenesPerCondition : kNoObjectScenes;
  for (int i = 0; i < empty; ++i) suite.scenes.push_back(gen.Empty("no_object", i));

  suite.models = gen.TakeModels();
  return suite;
}

absl::StatusOr<Suite> MakeLowTextureSuite(const SyntheticOptions& options) {
  // Each drawn object from its own generator, so none depends on another or on the scenes.
  auto object_rng = [&](int k) { return SceneRng(options.seed, "low_texture-object", k); };
  auto blurred = [&](int k) -> absl::StatusOr<ModelImage> {
    absl::StatusOr<ModelImage> photo = LoadModel(options, BlurredImageNames()[k]);
    if (!photo.ok()) return photo.status();
    photo->name = "blurred_" + photo->name;
    cv::GaussianBlur(photo->gray, photo->gray, cv::Size(), kBlurSigma);
    return photo;
  };
  absl::StatusOr<ModelImage> blurred0 = blurred(0);
  if (!blurred0.ok()) return blurred0.status();
  absl::StatusOr<ModelImage> blurred1 = blurred(1);
  if (!blurred1.ok()) return blurred1.status();
  auto stars = [&](int k, int count) {
    std::mt19937 rng = object_rng(k);
    return StarField(kLowTextureSize, count, rng);
  };
  auto blobs = [&](int k, int count) {
    std::mt19937 rng = object_rng(k);
    return SoftBlobs(kLowTextureSize, count, rng);
  };
  // Kinds alternate so quick mode's first scenes show two different ones.
  blurred0->split = kTuningSplit;
  std::vector<ModelImage> models = {
      {"stars_sparse", stars(0, 250), kTuningSplit},
      *std::move(blurred0),
      {"blobs_few", blobs(2, 20), kTuningSplit},
      {"stars_dense", stars(3, 600)},
      *std::move(blurred1),
      {"blobs_many", blobs(5, 40)},
      // More soft discs for tuning: of the three tuning objects above, one is found by every
      // pipeline, one by any with blobs, and one cannot be learned, so they could not rank blob
      // settings (docs/results.md, run 25).
      {"blobs_15", blobs(6, 15), kTuningSplit},
      {"blobs_25", blobs(7, 25), kTuningSplit},
      {"blobs_35", blobs(8, 35), kTuningSplit},
      {"blobs_45", blobs(9, 45), kTuningSplit},
  };
  const int low_texture = static_cast<int>(models.size());
  absl::StatusOr<std::vector<ModelImage>> catalogue = LoadCatalogue(options);
  if (!catalogue.ok()) return catalogue.status();
  for (ModelImage& m : *catalogue) models.push_back(std::move(m));
  absl::StatusOr<std::vector<cv::Mat>> clutter = LoadClutter(options);
  if (!clutter.ok()) return clutter.status();

  Suite suite;
  suite.name = "low_texture";
  suite.threshold_px = kThresholdPx;
  Generator gen(options, std::move(models), *std::move(clutter));
  const int scenes = options.quick ? kQuickLowTextureScenes : low_texture;
  for (int i = 0; i < scenes; ++i) suite.scenes.push_back(gen.Turned("low_texture", i, i));
  suite.models = gen.TakeModels();
  return suite;
}

absl::StatusOr<Suite> MakeLookalikeSuite(const SyntheticOptions& options) {
  // Pair i: A is catalogue picture 2i, B is A with a band of picture 2i + 1. No picture serves two
  // pairs, so the only shared content in the catalogue is within a pair.
  const int pairs = options.quick ? kQuickLookalikePairs : kLookalikePairs;
  std::vector<ModelImage> models;
  std::vector<std::string> notes;  // per model: what it shares with its twin, for scene names
  for (int i = 0; i < pairs; ++i) {
    absl::StatusOr<ModelImage> p = LoadModel(options, CatalogueImageNames()[2 * i]);
    if (!p.ok()) return p.status();
    absl::StatusOr<ModelImage> q = LoadModel(options, CatalogueImageNames()[2 * i + 1]);
    if (!q.ok()) return q.status();
    const double shared = kSharedFractions[i % kSharedFractions.size()];
    std::mt19937 rng = SceneRng(options.seed, "lookalikes-side", i);
    const Side side = static_cast<Side>(UniformInt(rng, 0, 3));
    const std::string a = p->name + "_A", b = p->name + "_B";
    const int percent = static_cast<int>(std::lround(100 * shared));
    notes.push_back(absl::StrFormat(" (%d%% shared with %s)", percent, b));
    notes.push_back(
        absl::StrFormat(" (%d%% shared with %s, the rest from %s)", percent, a, q->name));
    // Pairs alternate between the halves (each pair's A picture is an even catalogue index).
    const std::string_view split = i % 2 == 0 ? kTuningSplit : kTestSplit;
    models.push_back({a, p->gray, split});
    models.push_back({b, LookalikeVariant(p->gray, q->gray, shared, side), split});
  }
  absl::StatusOr<std::vector<cv::Mat>> clutter = LoadClutter(options);
  if (!clutter.ok()) return clutter.status();

  Suite suite;
  suite.name = "lookalikes";
  suite.threshold_px = kThresholdPx;
  Generator gen(options, std::move(models), *std::move(clutter));
  for (int i = 0; i < 2 * pairs; ++i) {
    suite.scenes.push_back(gen.Turned("lookalikes", i, i));
    suite.scenes.back().name += notes[i];
  }
  suite.models = gen.TakeModels();
  return suite;
}

absl::StatusOr<Suite> MakeCatalogueScalingSuite(const SyntheticOptions& options,
                                                const std::vector<ModelImage>& distractors,
                                                int size,
                                                const std::vector<std::string>& pipelines) {
  const int objects = SyntheticCatalogueSize(options);
  if (size < objects || size - objects > static_cast<int>(distractors.size())) {
    return absl::InvalidArgumentError(absl::StrCat("catalogue of ", size, " needs ", objects,
                                                   " objects and ", size - objects,
                                                   " distractors; have ", distractors.size()));
  }
  absl::StatusOr<std::vector<ModelImage>> models = LoadCatalogue(options);
  if (!models.ok()) return models.status();
  absl::StatusOr<std::vector<cv::Mat>> clutter = LoadClutter(options);
  if (!clutter.ok()) return clutter.status();
  Suite suite;
  suite.name = absl::StrCat("catalogue_", size);
  suite.threshold_px = kThresholdPx;
  suite.catalogue_scaling = true;
  suite.pipelines = pipelines;
  Generator gen(options, *std::move(models), *std::move(clutter));
  // Scenes are seeded by "catalogue", not the suite's name, so every size sees the same ones.
  for (int i = 0; i < objects; ++i) suite.scenes.push_back(gen.Turned("catalogue", i, i));
  for (int i = 0; i < objects; ++i) suite.scenes.push_back(gen.Empty("catalogue-empty", i));
  for (Scene& scene : suite.scenes) scene.condition = suite.name;
  suite.models = gen.TakeModels();
  suite.models.insert(suite.models.end(), distractors.begin(),
                      distractors.begin() + (size - objects));
  return suite;
}

}  // namespace bench
