#include "vision/planar/planar_recognizer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>

#include <opencv2/flann.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "vision/planar/direct_alignment.h"
#include "vision/planar/scale_space.h"
#include "vision/planar/view_simulation.h"
#include "vision/planar/zernike.h"

namespace vision {
namespace {

// Local Zernike moments: order and sampling of the disk, and the disk's radius in units of the
// corner's integration scale. See docs/architecture.md for how they were chosen.
constexpr int kMaxOrder = 8;
constexpr int kDiskSamples = 24;
constexpr double kSupport = 5.0;
// The stability of a model feature is measured at its position and 1 octave pixel away on each axis.
constexpr double kStabilityOffset = 1.0;
// Probability of a match given a model the match does not belong to (the paper's epsilon).
constexpr double kNoMatchProbability = 1e-3;
constexpr int kFlannTrees = 4;
// Leaves visited per query. 64 sufficed for frontal models; with simulated views the index holds
// about 2.5 times more rows and 64 missed one of two identical copies (docs/architecture.md).
constexpr int kFlannChecks = 128;
// Neighbours searched per scene feature: the nearest, its copies in other models, and the first
// that is no copy (Lowe's competitor). A neighbour is a copy of the nearest when the two model
// features are nearer each other than this fraction of the query's distance to the nearest: the
// query cannot tell them apart.
constexpr int kNeighbours = 6;
constexpr double kCopyDistance = 0.5;
// The side of the squares a scene's blob budget is counted in (PlanarOptions::scene_blobs_per_cell),
// scene pixels. 128 measured worse on the low-texture suite (docs/results.md, run 23).
constexpr int kSceneBlobCell = 64;
constexpr uint64_t kFlannSeed = 0x2001;
// Two features of one model show the same point of the object (one from the frontal image, one
// from a simulated view, or one corner at two levels) when they are at most this far apart:
// kSamePointPx model pixels, or kSamePointScales times the larger of their scales. Two inliers of
// a fit are one point found twice when they are within kSamePointPx on the model and in the
// scene (DistinctInliers).
constexpr double kSamePointPx = 2.0;
constexpr double kSamePointScales = 0.5;
// A scene feature's scale agrees with a homography when it is at most kScaleTolerance times larger
// or smaller than the model feature's scale times the homography's local scale there. Lenient:
// scales are sampled 3 levels an octave.
constexpr double kScaleTolerance = 2.0;
// Fits per object rejected for matches at the wrong scale after which the search for it ends.
constexpr int kMaxScaleRetries = 2;
// Guided matching after a detection (GuidedRefit): a model feature is paired with a scene corner
// within the inlier distance of where the homography puts it, at a scale that agrees, and at most
// kGuidedDistance times the scene's typical nearest-neighbour distance away in descriptor space.
// Chosen on the tuning split (docs/results.md).
constexpr double kGuidedDistance = 0.8;
static_assert(MagnitudeDescriptorSize(kMaxOrder) == kMagnitudeDescriptorSize);
static_assert(PhaseDescriptorSize(kMaxOrder) == kPhaseDescriptorSize);

const ZernikeBasis& Basis() {
  static const ZernikeBasis basis(kMaxOrder, kDiskSamples);
  return basis;
}

double MillisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

float Bilinear(const cv::Mat& img, double x, double y) {
  x = std::clamp(x, 0.0, img.cols - 1.0);
  y = std::clamp(y, 0.0, img.rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), std::max(0, img.cols - 2));
  const int y0 = std::min(static_cast<int>(y), std::max(0, img.rows - 2));
  const int x1 = std::min(x0 + 1, img.cols - 1), y1 = std::min(y0 + 1, img.rows - 1);
  const double fx = x - x0, fy = y - y0;
  const float* r0 = img.ptr<float>(y0);
  const float* r1 = img.ptr<float>(y1);
  return static_cast<float>((1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x1]) +
                            fy * ((1 - fx) * r1[x0] + fx * r1[x1]));
}

// Zernike moments of the disk around `k`, displaced by (dx, dy) octave pixels.
void DiskMoments(const ScaleSpace& space, const ScaleKeypoint& k, double dx, double dy,
                 std::span<std::complex<float>> out) {
  const cv::Mat& img = space.image(k.octave, k.level);
  const double cx = ScaleSpace::ToOctave(k.x, k.octave) + dx;
  const double cy = ScaleSpace::ToOctave(k.y, k.octave) + dy;
  const double radius = kSupport * space.sigma(k.level);
  const double half = kDiskSamples / 2.0;
  std::array<float, kDiskSamples * kDiskSamples> patch;
  for (int r = 0; r < kDiskSamples; ++r) {
    const double v = cy + ((r + 0.5) / half - 1) * radius;
    for (int c = 0; c < kDiskSamples; ++c) {
      patch[r * kDiskSamples + c] = Bilinear(img, cx + ((c + 0.5) / half - 1) * radius, v);
    }
  }
  Basis().Compute(patch, out);
}

double RowDistance(const cv::Mat& rows, int a, int b) {
  return cv::norm(rows.row(a), rows.row(b), cv::NORM_L2);
}

float Distance(const std::vector<float>& a, const std::vector<float>& b) {
  float d = 0;
  for (size_t i = 0; i < a.size(); ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(d);
}

const std::vector<float>& DescriptorOf(const PlanarFeature& f, DescriptorKind kind) {
  return kind == DescriptorKind::kPhase ? f.phase_descriptor : f.magnitude_descriptor;
}

int DescriptorSize(DescriptorKind kind) {
  return kind == DescriptorKind::kPhase ? kPhaseDescriptorSize : kMagnitudeDescriptorSize;
}

float StabilityOf(const PlanarFeature& f, DescriptorKind kind) {
  return kind == DescriptorKind::kPhase ? f.phase_stability : f.magnitude_stability;
}

// log10 of the binomial tail P(X >= k), X ~ B(n, p).
double Log10BinomialTail(int n, int k, double p) {
  if (k <= 0) return 0;
  if (k > n) return -std::numeric_limits<double>::infinity();
  const double lp = std::log(p), lq = std::log1p(-p);
  double max_term = -std::numeric_limits<double>::infinity();
  std::vector<double> terms;
  for (int j = k; j <= n; ++j) {
    const double t = std::lgamma(n + 1.0) - std::lgamma(j + 1.0) - std::lgamma(n - j + 1.0) +
                     j * lp + (n - j) * lq;
    terms.push_back(t);
    max_term = std::max(max_term, t);
  }
  double sum = 0;
  for (double t : terms) sum += std::exp(t - max_term);
  return (max_term + std::log(sum)) / std::numbers::ln10;
}

double Log10Choose(int n, int k) {
  return (std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0)) /
         std::numbers::ln10;
}

// Appends the features of `keypoints` (found in `space`) to `model`: descriptors sampled in
// `space`, positions mapped to model pixels by `to_model`, scales multiplied by `scale_factor`,
// and each feature's sensitivity (the spread of its descriptor over 5 positions, Kim and Kweon
// eq. 13). False if `stop` asked.
bool Describe(const ScaleSpace& space, const std::vector<ScaleKeypoint>& keypoints,
              const cv::Matx23d& to_model, double scale_factor, const StopRequested& stop,
              PlanarModel* model, std::vector<float>* sensitivity_magnitude,
              std::vector<float>* sensitivity_phase) {
  const double offsets[5][2] = {{0, 0},
                                {kStabilityOffset, 0},
                                {-kStabilityOffset, 0},
                                {0, kStabilityOffset},
                                {0, -kStabilityOffset}};
  std::vector<std::complex<float>> z(Basis().size());
  auto spread = [](const std::array<std::vector<float>, 5>& d) {
    std::vector<float> mean(d[0].size(), 0);
    for (const auto& v : d)
      for (size_t i = 0; i < v.size(); ++i) mean[i] += v[i] / 5;
    float s = 0;
    for (const auto& v : d) {
      const float distance = Distance(v, mean);
      s += distance * distance / 5;
    }
    return std::sqrt(s);
  };
  for (const ScaleKeypoint& k : keypoints) {
    if (model->features.size() % 128 == 127 && stop && stop()) return false;
    PlanarFeature f;
    const Point2d p = ApplyAffine(to_model, k.x, k.y);
    f.x = static_cast<float>(p.x);
    f.y = static_cast<float>(p.y);
    f.scale = static_cast<float>(k.sigma * scale_factor);
    std::array<std::vector<float>, 5> mags, phases;
    for (int i = 0; i < 5; ++i) {
      DiskMoments(space, k, offsets[i][0], offsets[i][1], z);
      MagnitudeDescriptor(z, Basis(), &mags[i]);
      PhaseDescriptor(z, Basis(), &phases[i]);
    }
    sensitivity_magnitude->push_back(spread(mags));
    sensitivity_phase->push_back(spread(phases));
    f.magnitude_descriptor = std::move(mags[0]);
    f.phase_descriptor = std::move(phases[0]);
    model->features.push_back(std::move(f));
  }
  return true;
}

// Whether two features of one model (entry, feature) show the same point of the object.
bool SamePoint(const PlanarCatalogue& catalogue, std::pair<int, int> a, std::pair<int, int> b) {
  const std::vector<PlanarFeature>& features = catalogue.entries()[a.first].model->features;
  const PlanarFeature& fa = features[a.second];
  const PlanarFeature& fb = features[b.second];
  return std::hypot(fa.x - fb.x, fa.y - fb.y) <=
         std::max(kSamePointPx, kSamePointScales * std::max(fa.scale, fb.scale));
}

// How many of a fit's inliers are distinct points. An inlier within kSamePointPx of another one
// both on the model and in the scene is that point found again (one corner at neighbouring
// scales, or from a simulated view), not more evidence: 4 points found 2 or 3 times each fit a
// homography exactly and counted 10 inliers (docs/results.md, run 23).
int DistinctInliers(const std::vector<Point2d>& model_points,
                    const std::vector<Point2d>& scene_points, const std::vector<uint8_t>& mask) {
  std::vector<int> inliers;
  for (int i = 0; i < static_cast<int>(mask.size()); ++i) {
    if (mask[i]) inliers.push_back(i);
  }
  // In order of scene x, each inlier is compared with the earlier ones at most kSamePointPx left.
  std::sort(inliers.begin(), inliers.end(),
            [&](int a, int b) { return scene_points[a].x < scene_points[b].x; });
  int distinct = 0;
  for (size_t i = 0; i < inliers.size(); ++i) {
    const Point2d& s = scene_points[inliers[i]];
    const Point2d& m = model_points[inliers[i]];
    bool again = false;
    for (size_t j = i; j-- > 0 && s.x - scene_points[inliers[j]].x <= kSamePointPx && !again;) {
      const Point2d& sj = scene_points[inliers[j]];
      const Point2d& mj = model_points[inliers[j]];
      again = std::hypot(s.x - sj.x, s.y - sj.y) <= kSamePointPx &&
              std::hypot(m.x - mj.x, m.y - mj.y) <= kSamePointPx;
    }
    distinct += !again;
  }
  return distinct;
}

struct Correspondence {
  int scene = 0;     // scene feature
  int feature = 0;   // model feature
  double weight = 0; // stability x similarity
};

// Scene corners bucketed in square cells, to find those near a point.
class CornerGrid {
 public:
  CornerGrid(std::span<const ScaleKeypoint> corners, int width, int height, double cell)
      : corners_(corners), cell_(cell), cols_(static_cast<int>(width / cell) + 1),
        rows_(static_cast<int>(height / cell) + 1), cells_(static_cast<size_t>(cols_) * rows_) {
    for (int i = 0; i < static_cast<int>(corners.size()); ++i) {
      cells_[CellOf(corners[i].y, rows_) * cols_ + CellOf(corners[i].x, cols_)].push_back(i);
    }
  }

  // Calls visit(i) for every corner i within `radius` of (x, y).
  template <typename Visit>
  void ForEachNear(double x, double y, double radius, Visit visit) const {
    const int c0 = CellOf(x - radius, cols_), c1 = CellOf(x + radius, cols_);
    const int r0 = CellOf(y - radius, rows_), r1 = CellOf(y + radius, rows_);
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        for (int i : cells_[r * cols_ + c]) {
          if (std::hypot(corners_[i].x - x, corners_[i].y - y) <= radius) visit(i);
        }
      }
    }
  }

 private:
  int CellOf(double v, int count) const {
    return std::clamp(static_cast<int>(std::floor(v / cell_)), 0, count - 1);
  }
  std::span<const ScaleKeypoint> corners_;
  double cell_;
  int cols_, rows_;
  std::vector<std::vector<int>> cells_;
};

// The scale `h` predicts in the scene for model feature `f`.
double ExpectedSigma(const Homography& h, const PlanarFeature& f) {
  return f.scale * LocalScale(h, {f.x, f.y});
}

bool ScaleAgrees(double sigma, double expected_sigma) {
  return sigma <= kScaleTolerance * expected_sigma && sigma * kScaleTolerance >= expected_sigma;
}

struct GuidedFit {
  HomographyFit fit;
  std::vector<Point2d> model_points, scene_points;  // the pairs the fit was made on
};

// Guided matching (Hartley and Zisserman, section 4.7.1) for an instance found at `h`: each model
// feature is paired with the scene corner nearest to it in descriptor space among those within the
// inlier distance of where `h` puts it, at a scale that agrees with the one `h` predicts, if that
// distance is at most kGuidedDistance times the scene's typical nearest-neighbour distance; a
// scene corner keeps its best pair. The homography is then refit on these pairs, each
// weighted by the inverse of its corner's scale (a corner's localisation error grows with its
// scale). Why: the catalogue-wide ratio test keeps only matches distinctive among all objects,
// often a cluster on part of the object, and a fit on a cluster is loose at the object's far
// corners; the geometry admits the rest of the object's matches.
GuidedFit GuidedRefit(const PlanarModel& model, DescriptorKind descriptor,
                      std::span<const ScaleKeypoint> corners, const cv::Mat& queries,
                      const CornerGrid& grid, double typical_distance, const Homography& h,
                      double inlier_threshold_px) {
  const double max_distance = kGuidedDistance * typical_distance;
  // Per scene corner: its best model feature and their distance.
  std::vector<std::pair<int, float>> best(corners.size(), {-1, 0});
  const int dims = queries.cols;
  for (int f = 0; f < static_cast<int>(model.features.size()); ++f) {
    const PlanarFeature& feature = model.features[f];
    Point2d p;
    if (!Apply(h, {feature.x, feature.y}, &p)) continue;
    const double expected_sigma = ExpectedSigma(h, feature);
    const float* d = DescriptorOf(feature, descriptor).data();
    int chosen = -1;
    float chosen_distance = static_cast<float>(max_distance);
    grid.ForEachNear(p.x, p.y, inlier_threshold_px, [&](int i) {
      if (!ScaleAgrees(corners[i].sigma, expected_sigma)) return;
      const float* q = queries.ptr<float>(i);
      float sum = 0;
      for (int k = 0; k < dims; ++k) sum += (q[k] - d[k]) * (q[k] - d[k]);
      const float distance = std::sqrt(sum);
      if (distance <= chosen_distance) chosen = i, chosen_distance = distance;
    });
    if (chosen >= 0 && (best[chosen].first < 0 || chosen_distance < best[chosen].second)) {
      best[chosen] = {f, chosen_distance};
    }
  }
  GuidedFit guided;
  std::vector<double> weights;
  for (size_t i = 0; i < corners.size(); ++i) {
    if (best[i].first < 0) continue;
    const PlanarFeature& f = model.features[best[i].first];
    guided.model_points.push_back({f.x, f.y});
    guided.scene_points.push_back({corners[i].x, corners[i].y});
    weights.push_back(1.0 / corners[i].sigma);
  }
  guided.fit = RefineHomography(guided.model_points, guided.scene_points, h, inlier_threshold_px,
                                weights);
  return guided;
}

// `gray` at most kPlanarPictureLongSide pixels on its long side.
PlanarPicture PictureOf(const cv::Mat& gray) {
  const double shrink =
      std::min(1.0, static_cast<double>(kPlanarPictureLongSide) / std::max(gray.cols, gray.rows));
  cv::Mat small = gray;
  if (shrink < 1) {
    const cv::Size size(std::max(1, static_cast<int>(std::lround(gray.cols * shrink))),
                        std::max(1, static_cast<int>(std::lround(gray.rows * shrink))));
    cv::resize(gray, small, size, 0, 0, cv::INTER_AREA);
  }
  PlanarPicture picture;
  picture.width = small.cols;
  picture.height = small.rows;
  picture.pixels.reserve(static_cast<size_t>(small.cols) * small.rows);
  for (int y = 0; y < small.rows; ++y) {
    const uint8_t* row = small.ptr<uint8_t>(y);
    picture.pixels.insert(picture.pixels.end(), row, row + small.cols);
  }
  return picture;
}

// The map from the frontal image, or an over-exposed copy of it, to model pixels.
const cv::Matx23d kNoWarp(1, 0, 0, 0, 1, 0);

// The scale space `options` ask for.
ScaleSpaceOptions SpaceOptions(const PlanarOptions& options) {
  ScaleSpaceOptions space;
  space.upsample_max_pixels = options.upsample_max_pixels;
  return space;
}

// Appends to `points` (corners of `space`) the strongest blobs `budget` allows that repeat none of
// them.
void AppendBlobs(const ScaleSpace& space, const BlobBudget& budget,
                 std::vector<ScaleKeypoint>* points) {
  if (budget.max_blobs <= 0 || budget.max_per_cell <= 0) return;
  const std::vector<ScaleKeypoint> found = space.DetectBlobs(budget, kSupport, *points);
  points->insert(points->end(), found.begin(), found.end());
}

// Blobs a model keeps of an image whose corners are limited to `max_corners`.
BlobBudget ModelBlobs(const PlanarOptions& options, int max_corners) {
  return {.max_blobs = static_cast<int>(std::lround(options.model_blob_share * max_corners))};
}

// The strongest `max_corners` corners of `space`, then its blobs if `blobs`.
std::vector<ScaleKeypoint> ModelPoints(const ScaleSpace& space, int max_corners, bool blobs,
                                       const PlanarOptions& options) {
  std::vector<ScaleKeypoint> points = space.DetectCorners(max_corners, kSupport);
  if (blobs) AppendBlobs(space, ModelBlobs(options, max_corners), &points);
  return points;
}

// The points a model learns from its frontal image `space`: its corners, and its blobs too when
// the corners are fewer than options.blob_model_corners, as `*blobs` then says.
std::vector<ScaleKeypoint> FrontalPoints(const ScaleSpace& space, int max_corners,
                                         const PlanarOptions& options, bool* blobs) {
  std::vector<ScaleKeypoint> points = space.DetectCorners(max_corners, kSupport);
  *blobs = options.model_blob_share > 0 &&
           points.size() < static_cast<size_t>(std::max(0, options.blob_model_corners));
  if (*blobs) AppendBlobs(space, ModelBlobs(options, max_corners), &points);
  return points;
}

// How many of the correspondences `h` maps within `distance` of their scene points.
int WithinDistance(const Homography& h, const std::vector<Point2d>& model,
                   const std::vector<Point2d>& scene, double distance) {
  int within = 0;
  for (size_t i = 0; i < model.size(); ++i) {
    Point2d p;
    within += Apply(h, model[i], &p) && std::hypot(p.x - scene[i].x, p.y - scene[i].y) <= distance;
  }
  return within;
}

// A later instance of an object overlapping an earlier one by more than this share of the smaller
// outline's area is the earlier one again. Set by geometry, not tuned: two copies overlap that much
// only when one hides most of the other, and the recogniser is asked to find objects up to half
// hidden. (Over the whole bench, both splits, 21 of the 25 later instances accepted overlapped an
// earlier one by more than 3/4.)
constexpr double kMaxInstanceOverlap = 0.75;

// Signed area of a polygon (positive when counter-clockwise in x-right, y-up terms).
double SignedArea(const std::vector<Point2d>& polygon) {
  double twice = 0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Point2d& p = polygon[i];
    const Point2d& q = polygon[(i + 1) % polygon.size()];
    twice += p.x * q.y - q.x * p.y;
  }
  return twice / 2;
}

// Area of the intersection of two outlines over the smaller one's area. Both are convex (a present
// detection's outline is plausible); the first is clipped by each edge of the second in double
// precision (Sutherland and Hodgman 1974). cv::intersectConvexConvex, in float, returned the whole
// smaller area for two copies side by side whose top and bottom edges were collinear to within
// rounding (`OverlappingCopiesAreTwoInstances`, once alignment made the edges inexact).
double OverlapOfSmaller(const std::array<Point2d, 4>& a, const std::array<Point2d, 4>& b) {
  std::vector<Point2d> clipped(a.begin(), a.end()), edge_of(b.begin(), b.end());
  if (SignedArea(clipped) < 0) std::reverse(clipped.begin(), clipped.end());
  if (SignedArea(edge_of) < 0) std::reverse(edge_of.begin(), edge_of.end());
  const double smaller = std::min(SignedArea(clipped), SignedArea(edge_of));
  if (!(smaller > 0)) return 0;
  for (size_t e = 0; e < edge_of.size() && !clipped.empty(); ++e) {
    const Point2d& p = edge_of[e];
    const Point2d& q = edge_of[(e + 1) % edge_of.size()];
    // > 0 left of p -> q: inside a counter-clockwise polygon.
    const auto side = [&](const Point2d& r) {
      return (q.x - p.x) * (r.y - p.y) - (q.y - p.y) * (r.x - p.x);
    };
    std::vector<Point2d> kept;
    for (size_t i = 0; i < clipped.size(); ++i) {
      const Point2d& u = clipped[i];
      const Point2d& v = clipped[(i + 1) % clipped.size()];
      const double su = side(u), sv = side(v);
      if (su >= 0) kept.push_back(u);
      if ((su >= 0) != (sv >= 0)) {
        const double t = su / (su - sv);
        kept.push_back({u.x + t * (v.x - u.x), u.y + t * (v.y - u.y)});
      }
    }
    clipped = std::move(kept);
  }
  return clipped.size() < 3 ? 0 : SignedArea(clipped) / smaller;
}

// How many of the scene features `of` show part of the picture one of `by` shows: their centres
// lie within the smaller of the two descriptor disks (the same feature among them). The relation
// is symmetric, so none of `of` is shared exactly when none of `by` is. Two look-alike
// models need not have learned the same points of the picture they share (each keeps its
// strongest), so their matches in one scene can be distinct features a few pixels apart on the
// same content (with blobs beside the corners, 12 to 15 of an absent look-alike's inliers were,
// enough to report it present: docs/results.md, run 13).
int SharedFeatures(std::span<const ScaleKeypoint> points, const std::vector<int>& of,
                   const std::vector<int>& by) {
  int shared = 0;
  for (int x : of) {
    const ScaleKeypoint& p = points[x];
    shared += std::any_of(by.begin(), by.end(), [&](int y) {
      const ScaleKeypoint& q = points[y];
      return std::hypot(p.x - q.x, p.y - q.y) <= kSupport * std::min(p.sigma, q.sigma);
    });
  }
  return shared;
}

}  // namespace

struct PlanarCatalogue::Index {
  cv::Mat descriptors;                       // one row per model feature, CV_32F
  std::vector<std::pair<int, int>> owner;    // row -> (entry, feature)
  std::unique_ptr<cv::flann::Index> flann;   // null when the catalogue has no features
};

std::vector<ScaleKeypoint> DetectPlanarKeypoints(const cv::Mat& gray, int max_corners,
                                                 const PlanarOptions& options) {
  bool blobs = false;
  return FrontalPoints(ScaleSpace(gray, SpaceOptions(options)), max_corners, options, &blobs);
}

PlanarOptions PaperOptions() {
  PlanarOptions o;
  o.descriptor = DescriptorKind::kMagnitude;
  o.homography = HomographyMethod::kLmeds;
  o.ratio_test = 1.0f;
  o.simulated_directions = 0;
  o.simulated_gains.clear();
  o.blob_model_corners = 0;
  o.align_directly = false;
  return o;
}

absl::StatusOr<PlanarModel> LearnPlanarModel(const cv::Mat& gray, double width_m,
                                             const PlanarOptions& options,
                                             const StopRequested& stop) {
  if (gray.empty() || gray.type() != CV_8UC1) {
    return absl::InvalidArgumentError("model image must be a non-empty 8-bit gray image");
  }
  if (gray.cols < 32 || gray.rows < 32) {
    return absl::InvalidArgumentError(
        absl::StrCat("model image is ", gray.cols, "x", gray.rows, "; at least 32x32 is needed"));
  }
  if (!std::isfinite(width_m) || width_m <= 0) {
    return absl::InvalidArgumentError(absl::StrCat("width_m must be finite and > 0, got ", width_m));
  }
  PlanarModel model;
  model.image_width = gray.cols;
  model.image_height = gray.rows;
  model.width_m = width_m;
  model.picture = PictureOf(gray);
  std::vector<float> sensitivity_magnitude, sensitivity_phase;
  const ScaleSpace space(gray, SpaceOptions(options));
  const std::vector<ScaleKeypoint> corners =
      FrontalPoints(space, options.max_model_features, options, &model.has_blobs);
  if (static_cast<int>(corners.size()) < options.min_inliers) {
    return absl::InvalidArgumentError(absl::StrCat(
        "model image has too little texture: ", corners.size(), " interest points, at least ",
        options.min_inliers, " are needed"));
  }
  if (!Describe(space, corners, kNoWarp, 1, stop, &model, &sensitivity_magnitude,
                &sensitivity_phase)) {
    return absl::CancelledError("learning was cancelled");
  }
  // Simulated tilted views: their corners, described in the view and placed in model pixels.
  for (int v = 0; v < options.simulated_directions && options.simulated_tilt > 1; ++v) {
    if (stop && stop()) return absl::CancelledError("learning was cancelled");
    const SimulatedView view =
        SimulateTilt(gray, options.simulated_tilt, 180.0 * v / options.simulated_directions);
    const ScaleSpace view_space(view.gray, SpaceOptions(options));
    std::vector<ScaleKeypoint> view_corners;
    for (const ScaleKeypoint& k :
         ModelPoints(view_space, options.max_model_features, model.has_blobs, options)) {
      if (static_cast<int>(view_corners.size()) >= options.max_view_features) break;
      const int x = std::clamp(static_cast<int>(std::lround(k.x)), 0, view.inside.cols - 1);
      const int y = std::clamp(static_cast<int>(std::lround(k.y)), 0, view.inside.rows - 1);
      // The whole disk the descriptor samples must show the model, not the canvas around it.
      if (view.inside.at<float>(y, x) < kSupport * k.sigma + 1) continue;
      view_corners.push_back(k);
    }
    if (!Describe(view_space, view_corners, view.to_model, std::sqrt(view.tilt), stop, &model,
                  &sensitivity_magnitude, &sensitivity_phase)) {
      return absl::CancelledError("learning was cancelled");
    }
  }
  // Over-exposed views: the corners clipping creates or moves. Their strongest corners also
  // repeat frontal ones where nothing clips; keeping those measured better on the tuning split
  // than spending the budget on changed corners only (docs/results.md, run 20). A view that clips
  // no pixel is the frontal image times the gain, which the descriptor is invariant to: skipped.
  double brightest = 0;
  cv::minMaxLoc(gray, nullptr, &brightest);
  for (const double gain : options.simulated_gains) {
    if (stop && stop()) return absl::CancelledError("learning was cancelled");
    if (brightest * gain <= 255) continue;
    cv::Mat exposed;
    gray.convertTo(exposed, CV_8U, gain);  // saturates at 255, as a sensor does
    const ScaleSpace view_space(exposed, SpaceOptions(options));
    if (!Describe(view_space,
                  ModelPoints(view_space, options.max_view_features, model.has_blobs, options),
                  kNoWarp, 1, stop, &model, &sensitivity_magnitude, &sensitivity_phase)) {
      return absl::CancelledError("learning was cancelled");
    }
  }
  // Stability is inversely proportional to sensitivity; relative to the model's median so that it
  // does not depend on the descriptor's units.
  auto median = [](std::vector<float> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return std::max(v[v.size() / 2], 1e-9f);
  };
  const float median_magnitude = median(sensitivity_magnitude);
  const float median_phase = median(sensitivity_phase);
  for (size_t i = 0; i < model.features.size(); ++i) {
    model.features[i].magnitude_stability = 1 / (1 + sensitivity_magnitude[i] / median_magnitude);
    model.features[i].phase_stability = 1 / (1 + sensitivity_phase[i] / median_phase);
  }
  return model;
}

absl::StatusOr<std::shared_ptr<const PlanarCatalogue>> PlanarCatalogue::Build(
    std::vector<PlanarCatalogueEntry> entries, DescriptorKind descriptor) {
  const int dims = DescriptorSize(descriptor);
  int rows = 0;
  for (const PlanarCatalogueEntry& e : entries) {
    for (const PlanarFeature& f : e.model->features) {
      if (static_cast<int>(DescriptorOf(f, descriptor).size()) != dims) {
        return absl::InvalidArgumentError(
            absl::StrCat("model '", e.key, "' has descriptors of length ",
                         DescriptorOf(f, descriptor).size(), "; the catalogue's are ", dims));
      }
    }
    rows += static_cast<int>(e.model->features.size());
  }
  std::shared_ptr<PlanarCatalogue> catalogue(new PlanarCatalogue());
  catalogue->has_blobs_ = std::any_of(entries.begin(), entries.end(), [](const auto& e) {
    return e.model->has_blobs;
  });
  catalogue->descriptor_ = descriptor;
  catalogue->index_ = std::make_unique<Index>();
  Index& index = *catalogue->index_;
  if (rows > 0) {
    index.descriptors.create(rows, dims, CV_32F);
    int row = 0;
    for (int e = 0; e < static_cast<int>(entries.size()); ++e) {
      const std::vector<PlanarFeature>& features = entries[e].model->features;
      for (int f = 0; f < static_cast<int>(features.size()); ++f, ++row) {
        const std::vector<float>& d = DescriptorOf(features[f], descriptor);
        std::copy(d.begin(), d.end(), index.descriptors.ptr<float>(row));
        index.owner.emplace_back(e, f);
      }
    }
    // FLANN draws its tree splits from the thread's cv::theRNG(): seed it so that one catalogue
    // always gives the same index (and results), whatever the caller drew before; then put the
    // caller's generator back.
    const cv::RNG caller = cv::theRNG();
    cv::theRNG() = cv::RNG(kFlannSeed);
    index.flann = std::make_unique<cv::flann::Index>(index.descriptors,
                                                     cv::flann::KDTreeIndexParams(kFlannTrees));
    cv::theRNG() = caller;
  }
  catalogue->entries_ = std::move(entries);
  return std::shared_ptr<const PlanarCatalogue>(std::move(catalogue));
}

PlanarCatalogue::~PlanarCatalogue() = default;

absl::StatusOr<PlanarRecognition> RecognizePlanar(const PlanarCatalogue& catalogue,
                                                  const cv::Mat& gray, const PlanarOptions& options,
                                                  const StopRequested& stop) {
  if (gray.empty() || gray.type() != CV_8UC1) {
    return absl::InvalidArgumentError("scene must be a non-empty 8-bit gray image");
  }
  if (catalogue.descriptor() != options.descriptor) {
    return absl::InvalidArgumentError("catalogue was built for another descriptor");
  }
  auto stopped = [&] { return stop && stop(); };
  const auto cancelled = [] { return absl::CancelledError("recognition was cancelled"); };
  PlanarRecognition result;
  const int entries = static_cast<int>(catalogue.entries().size());

  // 1. Interest points and their descriptors.
  auto start = std::chrono::steady_clock::now();
  const ScaleSpace space(gray, SpaceOptions(options));
  std::vector<ScaleKeypoint> corners = space.DetectCorners(options.max_scene_features, kSupport);
  if (catalogue.has_blobs()) {
    AppendBlobs(space, {.max_per_cell = options.scene_blobs_per_cell, .cell_size = kSceneBlobCell},
                &corners);
  }
  if (stopped()) return cancelled();
  const PlanarCatalogue::Index& index = catalogue.index();
  cv::Mat queries(static_cast<int>(corners.size()), DescriptorSize(options.descriptor), CV_32F);
  {
    std::vector<std::complex<float>> z(Basis().size());
    std::vector<float> d;
    for (size_t i = 0; i < corners.size(); ++i) {
      DiskMoments(space, corners[i], 0, 0, z);
      if (options.descriptor == DescriptorKind::kPhase) {
        PhaseDescriptor(z, Basis(), &d);
      } else {
        MagnitudeDescriptor(z, Basis(), &d);
      }
      std::copy(d.begin(), d.end(), queries.ptr<float>(i));  // d has the catalogue's length
      if (i % 256 == 255 && stopped()) return cancelled();
    }
  }
  result.scene_features = static_cast<int>(corners.size());
  result.timings.features_ms = MillisecondsSince(start);

  // 2. Matching: approximate nearest neighbours over all models at once, then the paper's
  // probabilistic vote: log P(H | M_i) summed over scene features, epsilon where a match belongs to
  // another model (a constant, so it drops out of the ranking).
  start = std::chrono::steady_clock::now();
  std::vector<std::vector<Correspondence>> matches(entries);
  std::vector<double> log_likelihood(entries, 0);
  double typical = 0;  // the scene's median nearest-neighbour distance
  if (index.flann && !corners.empty()) {
    const bool ratio = options.ratio_test < 1.0f;
    const int k = std::min(kNeighbours, index.descriptors.rows);
    cv::Mat neighbours, distances;
    index.flann->knnSearch(queries, neighbours, distances, k, cv::flann::SearchParams(kFlannChecks));
    if (stopped()) return cancelled();
    // Similarity is relative to the scene's typical nearest distance, so it needs no units.
    std::vector<float> nearest(distances.rows);
    for (int q = 0; q < distances.rows; ++q) nearest[q] = std::sqrt(distances.at<float>(q, 0));
    std::vector<float> sorted = nearest;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    typical = std::max(1e-9f, sorted[sorted.size() / 2]);
    const int rows = static_cast<int>(index.owner.size());
    // The catalogue rows a query matches, with their distances: the nearest and its copies.
    std::vector<std::pair<int, double>> group;
    std::vector<int> same_point;  // rows skipped as the same point as a match
    for (int q = 0; q < neighbours.rows; ++q) {
      const int nearest_row = neighbours.at<int>(q, 0);
      if (nearest_row < 0 || nearest_row >= rows) continue;
      group.assign(1, {nearest_row, nearest[q]});
      same_point.clear();
      // The nearest's copies in other models (the same picture learned twice, a shared logo) are
      // as near as it is and must not count against it; the first neighbour that is no copy is
      // the competitor of Lowe's test. A second neighbour in the nearest's own model is repeated
      // texture, a competitor as before.
      double competitor = std::numeric_limits<double>::infinity();
      for (int j = 1; j < k; ++j) {
        const int row = neighbours.at<int>(q, j);
        if (row < 0 || row >= rows) continue;
        // A feature at the same place as a match of its model (the same point of the object
        // learned from another simulated view), or a copy of such a feature in another model, is
        // no competitor, and no second match.
        const auto member = std::find_if(group.begin(), group.end(), [&](const auto& g) {
          return index.owner[g.first].first == index.owner[row].first;
        });
        if ((member != group.end() && SamePoint(catalogue, index.owner[member->first],
                                                index.owner[row])) ||
            std::any_of(same_point.begin(), same_point.end(), [&](int s) {
              return RowDistance(index.descriptors, row, s) <= kCopyDistance * nearest[q];
            })) {
          same_point.push_back(row);
          continue;
        }
        const bool new_model = member == group.end();
        const double d = std::sqrt(distances.at<float>(q, j));
        if (new_model && RowDistance(index.descriptors, row, nearest_row) <=
                             kCopyDistance * nearest[q]) {
          group.emplace_back(row, d);
          continue;
        }
        competitor = d;
        break;
      }
      if (ratio && nearest[q] >= options.ratio_test * competitor) continue;
      for (const auto& [row, d] : group) {
        const auto [e, f] = index.owner[row];
        const double stability = StabilityOf(catalogue.entries()[e].model->features[f],
                                             options.descriptor);
        const double similarity = 1 / (1 + d / typical);
        matches[e].push_back({q, f, stability * similarity});
        log_likelihood[e] += std::log(stability * similarity / kNoMatchProbability);
      }
    }
  }
  std::vector<int> order(entries);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return log_likelihood[a] > log_likelihood[b]; });
  result.timings.match_ms = MillisecondsSince(start);

  // 3. Verification, most probable model first: robust homography, a-contrario significance and a
  // plausible outline; repeated on the remaining matches for further instances.
  start = std::chrono::steady_clock::now();
  HomographyOptions fit_options;
  fit_options.method = options.homography;
  fit_options.inlier_threshold_px = options.inlier_threshold_px;
  fit_options.ordered = true;
  const double inlier_probability =
      std::min(0.5, std::numbers::pi * options.inlier_threshold_px * options.inlier_threshold_px /
                        (static_cast<double>(gray.cols) * gray.rows));
  const double log10_models = std::log10(std::max(1, entries));
  // Number of false alarms (a-contrario RANSAC, Moisan, Moulon and Monasse 2012) of `inliers` among
  // `n` matches: how many hypotheses this good chance alone would give if the matches were random,
  // over the models tried, the choices of inlier count (n - 4) and of sample and inlier set. Score
  // 1 / (1 + NFA) is 0.5 at one expected false alarm.
  const auto score_of = [&](int n, int inliers) {
    const double log10_nfa = log10_models + std::log10(std::max(1.0, n - 4.0)) + Log10Choose(n, 4) +
                             Log10BinomialTail(n - 4, inliers - 4, inlier_probability);
    return 1 / (1 + std::pow(10.0, std::min(log10_nfa, 300.0)));
  };
  std::vector<PlanarDetection> present, absent;
  std::vector<std::vector<int>> present_inliers;  // per present detection, its scene features
  std::optional<CornerGrid> grid;  // built for the first present detection
  for (int e : order) {
    if (stopped()) return cancelled();
    const PlanarModel& model = *catalogue.entries()[e].model;
    // Best first, for the homography's ordered sampling: the vote's weight (stability times
    // similarity) is the paper's P(match | model), so likely matches are tried first.
    std::vector<Correspondence> remaining = matches[e];
    std::stable_sort(remaining.begin(), remaining.end(),
                     [](const Correspondence& a, const Correspondence& b) {
                       return a.weight > b.weight;
                     });
    PlanarDetection best_rejected;
    best_rejected.entry = e;
    best_rejected.matches = static_cast<int>(remaining.size());
    int instances = 0;
    int scale_retries = 0;
    while (instances < options.max_instances &&
           static_cast<int>(remaining.size()) >= std::max(4, options.min_inliers)) {
      std::vector<Point2d> model_points, scene_points;
      for (const Correspondence& c : remaining) {
        const PlanarFeature& f = model.features[c.feature];
        model_points.push_back({f.x, f.y});
        scene_points.push_back({corners[c.scene].x, corners[c.scene].y});
      }
      fit_options.seed = 0x5eed + instances;
      absl::StatusOr<HomographyFit> fit =
          EstimateHomography(model_points, scene_points, fit_options);
      if (!fit.ok()) break;
      const int n = static_cast<int>(remaining.size());
      // The fit counts positions only. An inlier whose scales disagree with it is chance: a steep
      // perspective fit crowds the model's points together, and unrelated matches then land within
      // the inlier distance (both of ours' false positives in run 13, 8 inliers each with 2 and 3
      // at the predicted scale; docs/results.md, run 14).
      std::vector<int> wrong_scale;
      for (int i = 0; i < n; ++i) {
        if (fit->inlier_mask[i] &&
            !ScaleAgrees(corners[remaining[i].scene].sigma,
                         ExpectedSigma(fit->h, model.features[remaining[i].feature]))) {
          fit->inlier_mask[i] = 0;
          --fit->inliers;
          wrong_scale.push_back(i);
        }
      }
      PlanarDetection d;
      d.entry = e;
      d.homography = fit->h;
      d.inliers = DistinctInliers(model_points, scene_points, fit->inlier_mask);
      d.matches = n;
      d.instance = instances;
      d.score = score_of(n, d.inliers);
      // The model's corners mapped by `h` into `outline`; whether a real view gives that outline.
      const auto plausible_outline = [&](const Homography& h, std::array<Point2d, 4>* outline) {
        const std::array<Point2d, 4> corners_model{
            Point2d{0, 0}, Point2d{double(model.image_width), 0},
            Point2d{double(model.image_width), double(model.image_height)},
            Point2d{0, double(model.image_height)}};
        for (int c = 0; c < 4; ++c) {
          if (!Apply(h, corners_model[c], &(*outline)[c])) return false;
        }
        return PlausibleOutline(h, model.image_width, model.image_height, 8.0, 8.0);
      };
      const bool plausible = plausible_outline(fit->h, &d.outline);
      // No real view of the plane gives an implausible outline: such a fit is chance, whatever its
      // inlier count.
      if (!plausible) d.score = 0;
      d.present = plausible && d.inliers >= options.min_inliers &&
                  d.score >= options.decision_threshold;
      if (!d.present) {
        if (d.score > best_rejected.score || best_rejected.inliers == 0) best_rejected = d;
        best_rejected.present = false;
        best_rejected.instance = 0;
        // A fit made of matches at the wrong scale (several scene features on one model feature,
        // say) can outscore the right one among many matches; its matches fit nothing, so the
        // search goes on without them, a bounded number of times.
        if (!wrong_scale.empty() && scale_retries < kMaxScaleRetries) {
          ++scale_retries;
          for (auto i = wrong_scale.rbegin(); i != wrong_scale.rend(); ++i) {
            remaining.erase(remaining.begin() + *i);
          }
          continue;
        }
        break;
      }
      ++instances;
      // The next instance may only use matches this one does not explain.
      std::vector<Correspondence> rest;
      std::vector<int> explained;
      for (int i = 0; i < n; ++i) {
        if (fit->inlier_mask[i]) {
          explained.push_back(remaining[i].scene);
          d.inlier_model.push_back(model_points[i]);
          d.inlier_scene.push_back(scene_points[i]);
        } else {
          rest.push_back(remaining[i]);
        }
      }
      // The guided fit replaces the instance's when it keeps at least as many inliers and a
      // plausible outline; the score and the features it explains stay the unguided ones.
      if (!grid) grid.emplace(corners, gray.cols, gray.rows, 2 * options.inlier_threshold_px);
      GuidedFit guided = GuidedRefit(model, options.descriptor, corners, queries, *grid, typical,
                                     d.homography, options.inlier_threshold_px);
      std::array<Point2d, 4> outline;
      if (guided.fit.inliers >= fit->inliers && plausible_outline(guided.fit.h, &outline)) {
        d.homography = guided.fit.h;
        d.outline = outline;
        d.inlier_model.clear();
        d.inlier_scene.clear();
        for (size_t i = 0; i < guided.model_points.size(); ++i) {
          if (!guided.fit.inlier_mask[i]) continue;
          d.inlier_model.push_back(guided.model_points[i]);
          d.inlier_scene.push_back(guided.scene_points[i]);
        }
      }
      // Direct alignment, kept when it raises the picture's correlation with the scene and still
      // explains the points: half of the inliers at least stay within the inlier distance (a
      // second copy of the object in view correlates better than a partly hidden first one).
      if (options.align_directly && !model.picture.pixels.empty()) {
        const cv::Mat picture(model.picture.height, model.picture.width, CV_8UC1,
                              const_cast<uint8_t*>(model.picture.pixels.data()));
        absl::StatusOr<DirectAlignment> aligned = AlignHomography(
            picture, model.image_width, model.image_height, gray, d.homography, {}, stop);
        if (aligned.status().code() == absl::StatusCode::kCancelled) return cancelled();
        if (aligned.ok() && aligned->correlation_after > aligned->correlation_before &&
            2 * WithinDistance(aligned->h, d.inlier_model, d.inlier_scene,
                               options.inlier_threshold_px) >=
                static_cast<int>(d.inlier_model.size()) &&
            plausible_outline(aligned->h, &outline)) {
          d.homography = aligned->h;
          d.outline = outline;
        }
      }
      // A later instance lying mostly over an earlier one of the same object is that instance
      // found again from its leftover matches (model features of other simulated views, guided
      // pairs): two copies of a flat object overlap that much only when one hides most of the
      // other, beyond the occlusion the recogniser is asked to handle (docs/results.md).
      const bool repeat = std::any_of(present.begin(), present.end(), [&](const PlanarDetection& p) {
        return p.entry == e && OverlapOfSmaller(p.outline, d.outline) > kMaxInstanceOverlap;
      });
      if (repeat) break;
      present.push_back(std::move(d));
      present_inliers.push_back(std::move(explained));
      remaining = std::move(rest);
    }
    if (instances == 0) absent.push_back(best_rejected);
  }

  // 4. Look-alikes. An object that shares a logo or part of its picture with the one in view
  // matches the shared part too, through the same scene features or ones beside them
  // (SharedFeatures). A detection stays present only if its scene features that no overlapping
  // detection of another object shares make it significant on their own, or if the other's own
  // features do not either: two identical pictures are then both reported, with equal scores and
  // outlines, and the ambiguity is visible.
  const auto significant = [&](const PlanarDetection& d, int own) {
    return own >= options.min_inliers && score_of(d.matches, own) >= options.decision_threshold;
  };
  std::vector<bool> is_explained(present.size(), false);
  std::vector<int> own_inliers(present.size());
  for (size_t b = 0; b < present.size(); ++b) {
    own_inliers[b] = present[b].inliers;
    for (size_t a = 0; a < present.size(); ++a) {
      if (present[a].entry == present[b].entry) continue;
      const std::vector<int>& ia = present_inliers[a];
      const std::vector<int>& ib = present_inliers[b];
      const int shared_b = SharedFeatures(corners, ib, ia);
      if (shared_b == 0) continue;  // then none of a's is shared either
      const int shared_a = SharedFeatures(corners, ia, ib);
      const int own_a = static_cast<int>(ia.size()) - shared_a;
      const int own_b = static_cast<int>(ib.size()) - shared_b;
      if (significant(present[a], own_a) && !significant(present[b], own_b)) {
        is_explained[b] = true;
        own_inliers[b] = std::min(own_inliers[b], own_b);
      }
    }
  }
  // An explained detection is reported absent, scored by its own evidence, unless another instance
  // of its object stays present.
  std::vector<PlanarDetection> kept;
  std::vector<PlanarDetection> explained;  // at most one per entry: the best by own evidence
  for (size_t i = 0; i < present.size(); ++i) {
    if (!is_explained[i]) {
      kept.push_back(present[i]);
      continue;
    }
    PlanarDetection d = present[i];
    d.present = false;
    d.instance = 0;
    d.score = score_of(d.matches, own_inliers[i]);
    const auto same = std::find_if(explained.begin(), explained.end(),
                                   [&](const PlanarDetection& x) { return x.entry == d.entry; });
    if (same == explained.end()) {
      explained.push_back(d);
    } else if (d.score > same->score) {
      *same = d;
    }
  }
  for (const PlanarDetection& d : explained) {
    if (std::none_of(kept.begin(), kept.end(),
                     [&](const PlanarDetection& k) { return k.entry == d.entry; })) {
      absent.push_back(d);
    }
  }
  present = std::move(kept);
  result.timings.verify_ms = MillisecondsSince(start);
  std::stable_sort(present.begin(), present.end(),
                   [](const PlanarDetection& a, const PlanarDetection& b) { return a.score > b.score; });
  result.detections = std::move(present);
  result.detections.insert(result.detections.end(), absent.begin(), absent.end());
  return result;
}

}  // namespace vision
