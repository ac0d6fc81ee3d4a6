#include "bench/track_scenes.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "vision/geometry/homography.h"

namespace bench {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMinDepth = 0.05;  // metres; closer vertices are refused, not clipped
constexpr int kMaxFrames = 10000;
constexpr int kMaxSupersample = 8;
// Full occlusion: the panel slides in over kSlideFrames, hides the box for kHiddenFrames, slides
// out.
constexpr int kHiddenFrames = 10;
constexpr int kSlideFrames = 4;

absl::Status Invalid(std::string_view what) {
  return absl::InvalidArgumentError(
      absl::StrCat("track scene: ", absl::string_view(what.data(), what.size())));
}

// Independent streams per purpose, so that e.g. the illumination condition sees the very textures
// and trajectory of the smooth one with the same seed.
cv::RNG Stream(uint64_t seed, uint64_t purpose) {
  return cv::RNG(seed * 0x9E3779B97F4A7C15ull + purpose * 0xBF58476D1CE4E5B9ull + 1);
}

// ---- Model checks and face layout ----

struct Face {
  // Model vertex indices in texture order: texture corners (-0.5, -0.5), (w - 0.5, -0.5),
  // (w - 0.5, h - 0.5), (-0.5, h - 0.5) map to a, b, c, d. (b - a) x (d - a) points into the box,
  // so the texture reads unmirrored from outside, and a -> b is the longer side.
  std::array<int, 4> corner{};
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // outward, unit, object frame
  int texture_w = 0, texture_h = 0;
};

absl::StatusOr<std::vector<Face>> LayOutFaces(const vision::CadModel& model, double px_per_m) {
  const std::vector<Eigen::Vector3d>& p = model.points;
  if (p.size() < 4 || model.faces.size() < 4) return Invalid("model is not a closed solid");
  Eigen::Vector3d lo = p.front(), hi = p.front();
  for (const Eigen::Vector3d& v : p) {
    if (!v.allFinite()) return Invalid("model has a non-finite vertex");
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const double tolerance = 1e-6 * std::max((hi - lo).norm(), 1e-9);
  std::vector<Face> faces;
  for (size_t f = 0; f < model.faces.size(); ++f) {
    const std::vector<int>& idx = model.faces[f];
    if (idx.size() != 4) return Invalid(absl::StrCat("face ", f, " is not a quad"));
    for (int i : idx) {
      if (i < 0 || i >= static_cast<int>(p.size())) {
        return Invalid(absl::StrCat("face ", f, " has a vertex out of range"));
      }
    }
    // Newell's normal: exact for planar polygons, robust to a near-collinear corner.
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (int i = 0; i < 4; ++i) n += p[idx[i]].cross(p[idx[(i + 1) % 4]]);
    if (n.norm() < tolerance * tolerance)
      return Invalid(absl::StrCat("face ", f, " is degenerate"));
    n.normalize();
    for (int i = 0; i < 4; ++i) {
      const Eigen::Vector3d e0 = p[idx[(i + 1) % 4]] - p[idx[i]];
      const Eigen::Vector3d e1 = p[idx[(i + 2) % 4]] - p[idx[(i + 1) % 4]];
      if (std::abs((p[idx[i]] - p[idx[0]]).dot(n)) > tolerance) {
        return Invalid(absl::StrCat("face ", f, " is not planar"));
      }
      if (e0.cross(e1).dot(n) <= 0) return Invalid(absl::StrCat("face ", f, " is not convex"));
    }
    // Convex solid, normals outward: every vertex on the inner side of every face.
    for (const Eigen::Vector3d& v : p) {
      if ((v - p[idx[0]]).dot(n) > tolerance) {
        return Invalid(absl::StrCat("model is not convex, or face ", f, " points inward"));
      }
    }
    // Reversed order (a, b, c, d) = (v0, v3, v2, v1), started so that a -> b is the longer side.
    std::array<int, 4> r = {idx[0], idx[3], idx[2], idx[1]};
    if ((p[r[1]] - p[r[0]]).norm() < (p[r[3]] - p[r[0]]).norm()) {
      r = {r[1], r[2], r[3], r[0]};
    }
    Face face;
    face.corner = r;
    face.normal = n;
    const double u = std::max((p[r[1]] - p[r[0]]).norm(), (p[r[2]] - p[r[3]]).norm());
    const double v = std::max((p[r[3]] - p[r[0]]).norm(), (p[r[2]] - p[r[1]]).norm());
    face.texture_w = std::max(8, static_cast<int>(std::lround(u * px_per_m)));
    face.texture_h = std::max(8, static_cast<int>(std::lround(v * px_per_m)));
    if (static_cast<int64_t>(face.texture_w) * face.texture_h > (int64_t{1} << 26)) {
      return Invalid(absl::StrCat("face ", f, " texture would exceed 64 Mpixel"));
    }
    faces.push_back(face);
  }
  return faces;
}

// ---- Textures ----

cv::Scalar RandomColor(cv::RNG& rng, int lo, int hi) {
  return cv::Scalar(rng.uniform(lo, hi), rng.uniform(lo, hi), rng.uniform(lo, hi));
}

// Printed-box-like artwork: a base colour, blobs of 2-12 mm, and lines of text-like strokes
// (letters 3-6 mm high), so faces have the inner edges and the features real packaging has.
cv::Mat MakeFaceTexture(cv::RNG& rng, int w, int h, double px_per_m, int base_lo, int base_hi) {
  const double px_per_mm = px_per_m / 1000;
  cv::Mat texture(h, w, CV_8UC3, RandomColor(rng, base_lo, base_hi));
  const int blobs = std::max(4, static_cast<int>(w * h / (px_per_mm * px_per_mm * 400)));
  for (int i = 0; i < blobs; ++i) {
    const cv::Point centre(rng.uniform(0, w), rng.uniform(0, h));
    const cv::Size axes(std::max(1, static_cast<int>(rng.uniform(2.0, 12.0) * px_per_mm)),
                        std::max(1, static_cast<int>(rng.uniform(2.0, 12.0) * px_per_mm)));
    cv::ellipse(texture, centre, axes, rng.uniform(0.0, 180.0), 0, 360, RandomColor(rng, 30, 230),
                cv::FILLED, cv::LINE_AA);
  }
  const int thickness = std::max(1, static_cast<int>(std::lround(0.6 * px_per_mm)));
  const double line_gap = 12 * px_per_mm;
  for (double y = rng.uniform(4.0, 10.0) * px_per_mm; y < h - 4 * px_per_mm; y += line_gap) {
    const double letter_h = rng.uniform(3.0, 6.0) * px_per_mm;
    const double letter_w = 0.6 * letter_h;
    const cv::Scalar ink = RandomColor(rng, 0, 70);
    double x = rng.uniform(2.0, 8.0) * px_per_mm;
    while (x + letter_w < w - 2 * px_per_mm) {
      const int letters = rng.uniform(2, 8);
      for (int l = 0; l < letters && x + letter_w < w - 2 * px_per_mm; ++l, x += 1.3 * letter_w) {
        const int strokes = rng.uniform(1, 4);
        for (int s = 0; s < strokes; ++s) {
          const cv::Point2d a(x + rng.uniform(0.0, letter_w), y + rng.uniform(0.0, letter_h));
          const cv::Point2d b(x + rng.uniform(0.0, letter_w), y + rng.uniform(0.0, letter_h));
          cv::line(texture, a, b, ink, thickness, cv::LINE_AA);
        }
      }
      x += 1.5 * letter_w;  // word gap
    }
  }
  return texture;
}

// A backdrop behind the box, darker than the box's print and out of focus, as a table or shelf
// under a lit object: shapes, a few long straight edges (the distractors an edge tracker meets) and
// discs, in low to mid contrast.
cv::Mat MakeBackdrop(cv::RNG& rng, int w, int h) {
  cv::Mat backdrop(h, w, CV_8UC3, RandomColor(rng, 50, 100));
  const double scale = std::sqrt(w * h / (640.0 * 480.0));
  for (int i = 0; i < 24; ++i) {
    const cv::RotatedRect rect(
        cv::Point2f(rng.uniform(0.f, 1.f) * w, rng.uniform(0.f, 1.f) * h),
        cv::Size2f(rng.uniform(20.f, 160.f) * scale, rng.uniform(20.f, 160.f) * scale),
        rng.uniform(0.f, 180.f));
    cv::Point2f corners[4];
    rect.points(corners);
    std::vector<cv::Point> poly(corners, corners + 4);
    cv::fillConvexPoly(backdrop, poly, RandomColor(rng, 30, 140), cv::LINE_AA);
  }
  for (int i = 0; i < 12; ++i) {
    cv::circle(backdrop, cv::Point(rng.uniform(0, w), rng.uniform(0, h)),
               static_cast<int>(rng.uniform(8.0, 50.0) * scale), RandomColor(rng, 30, 140),
               cv::FILLED, cv::LINE_AA);
  }
  for (int i = 0; i < 10; ++i) {
    cv::line(backdrop, cv::Point(rng.uniform(0, w), rng.uniform(0, h)),
             cv::Point(rng.uniform(0, w), rng.uniform(0, h)), RandomColor(rng, 20, 170),
             rng.uniform(2, 6), cv::LINE_AA);
  }
  cv::GaussianBlur(backdrop, backdrop, cv::Size(0, 0), 1.2);
  return backdrop;
}

// B G R in [0, 255] and alpha 1: premultiplied, so a bilinear warp with a zero border gives the
// coverage-weighted colour and the coverage at once.
cv::Mat Premultiplied(const cv::Mat& bgr) {
  cv::Mat f;
  bgr.convertTo(f, CV_32F);
  std::vector<cv::Mat> channels;
  cv::split(f, channels);
  channels.push_back(cv::Mat(bgr.size(), CV_32F, cv::Scalar(1)));
  cv::Mat out;
  cv::merge(channels, out);
  return out;
}

// ---- Trajectories ----

// Rotation about camera axes through the model's centre, and translation of that centre, each
// component amp * sin(freq * frame): frame 0 is the base pose.
struct Motion {
  double rot_deg[3];
  double rot_period[3];  // frames
  double trans_m[3];
  double trans_period[3];
};

Motion MotionOf(TrackCondition condition) {
  switch (condition) {
    case TrackCondition::kFastMotion:
      return {{15, 30, 10}, {30, 40, 50}, {0.06, 0.04, 0.04}, {30, 24, 36}};
    case TrackCondition::kMotionBlur:
      return {{10, 20, 6}, {60, 50, 70}, {0.05, 0.03, 0.03}, {45, 40, 60}};
    default:  // smooth orbit; also under the illumination and occlusion conditions
      return {{10, 25, 8}, {150, 160, 190}, {0.03, 0.02, 0.04}, {170, 140, 200}};
  }
}

class Trajectory {
 public:
  Trajectory(const Motion& motion, cv::RNG& rng, const Eigen::Matrix3d& base_rotation,
             const Eigen::Vector3d& start_centre, const Eigen::Vector3d& model_centre)
      : base_rotation_(base_rotation), start_centre_(start_centre), model_centre_(model_centre) {
    // The seed picks each component's direction and detunes its frequency by up to 15 %.
    for (int k = 0; k < 3; ++k) {
      const double sign_r = rng.uniform(0, 2) ? 1 : -1;
      const double sign_t = rng.uniform(0, 2) ? 1 : -1;
      rot_amp_[k] = sign_r * motion.rot_deg[k] * kPi / 180;
      rot_freq_[k] = 2 * kPi / motion.rot_period[k] * rng.uniform(0.85, 1.15);
      trans_amp_[k] = sign_t * motion.trans_m[k];
      trans_freq_[k] = 2 * kPi / motion.trans_period[k] * rng.uniform(0.85, 1.15);
    }
  }

  // Camera from object at (fractional) frame time `tau`.
  vision::SE3 At(double tau) const {
    Eigen::Vector3d phi, shift;
    for (int k = 0; k < 3; ++k) {
      phi[k] = rot_amp_[k] * std::sin(rot_freq_[k] * tau);
      shift[k] = trans_amp_[k] * std::sin(trans_freq_[k] * tau);
    }
    const Eigen::Matrix3d r = vision::ExpSO3(phi) * base_rotation_;
    return vision::SE3(r, start_centre_ + shift - r * model_centre_);
  }

 private:
  Eigen::Matrix3d base_rotation_;
  Eigen::Vector3d start_centre_, model_centre_;
  double rot_amp_[3], rot_freq_[3], trans_amp_[3], trans_freq_[3];
};

// Shows the front face about 35 deg off its normal, the camera's x axis along the face texture's
// u (a -> b); the faces across the texture's top (a-b) and right (b-c) edges are in view too.
Eigen::Matrix3d BaseRotation(const vision::CadModel& model, const Face& front) {
  const Eigen::Vector3d& a = model.points[front.corner[0]];
  const Eigen::Vector3d e1 = (model.points[front.corner[1]] - a).normalized();
  const Eigen::Vector3d e2 = front.normal.cross(e1);
  const Eigen::Vector3d z = (-front.normal - 0.4 * e1 - 0.6 * e2).normalized();
  const Eigen::Vector3d x = (e1 - e1.dot(z) * z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.row(0) = x.transpose();
  r.row(1) = y.transpose();
  r.row(2) = z.transpose();
  return r;
}

// ---- Rendering ----

struct Intrinsics {
  double fx, fy, cx, cy;
  Eigen::Vector2d Project(const Eigen::Vector3d& p) const {
    return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
  }
};

// Image pixel -> pixel of the supersampled layer over `roi` (pixel centres at (j + 0.5) / s).
Eigen::Matrix3d ToLayer(const cv::Rect& roi, int s) {
  Eigen::Matrix3d m;
  m << s, 0, s * (0.5 - roi.x) - 0.5, 0, s, s * (0.5 - roi.y) - 0.5, 0, 0, 1;
  return m;
}

// Bounding box of image points, grown by `margin`, clipped to `frame`.
cv::Rect BoundsOf(const std::vector<Eigen::Vector2d>& points, int margin, const cv::Rect& frame) {
  double x0 = points.front().x(), x1 = x0, y0 = points.front().y(), y1 = y0;
  for (const Eigen::Vector2d& q : points) {
    x0 = std::min(x0, q.x());
    x1 = std::max(x1, q.x());
    y0 = std::min(y0, q.y());
    y1 = std::max(y1, q.y());
  }
  const cv::Rect box(cv::Point(static_cast<int>(std::floor(x0)) - margin,
                               static_cast<int>(std::floor(y0)) - margin),
                     cv::Point(static_cast<int>(std::ceil(x1)) + margin + 1,
                               static_cast<int>(std::ceil(y1)) + margin + 1));
  return box & frame;
}

// Adds `texture` (premultiplied CV_32FC4) seen through `texture_to_image` to `layer` (CV_32FC4,
// supersampled over `roi`), colour scaled by `shade`. `outline` (image pixels) bounds the result.
void WarpInto(const cv::Mat& texture, const Eigen::Matrix3d& texture_to_image,
              const std::vector<Eigen::Vector2d>& outline, const cv::Rect& roi, int s, float shade,
              cv::Mat& layer) {
  std::vector<Eigen::Vector2d> in_layer;
  const Eigen::Matrix3d to_layer = ToLayer(roi, s);
  for (const Eigen::Vector2d& q : outline) {
    const Eigen::Vector3d l = to_layer * q.homogeneous();
    in_layer.push_back(l.hnormalized());
  }
  const cv::Rect part = BoundsOf(in_layer, 2, cv::Rect(0, 0, layer.cols, layer.rows));
  if (part.empty()) return;
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift(0, 2) = -part.x;
  shift(1, 2) = -part.y;
  const Eigen::Matrix3d m = shift * to_layer * texture_to_image;
  cv::Mat mcv(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) mcv.at<double>(r, c) = m(r, c);
  }
  cv::Mat warped;
  cv::warpPerspective(texture, warped, mcv, part.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                      cv::Scalar::all(0));
  cv::multiply(warped, cv::Scalar(shade, shade, shade, 1), warped);
  layer(part) += warped;
}

// Downsamples a supersampled layer to its ROI's size (exact box averaging) and clamps alpha to 1.
cv::Mat Resolve(const cv::Mat& layer_ss, const cv::Size& size) {
  cv::Mat layer;
  cv::resize(layer_ss, layer, size, 0, 0, cv::INTER_AREA);
  for (int y = 0; y < layer.rows; ++y) {
    cv::Vec4f* row = layer.ptr<cv::Vec4f>(y);
    for (int x = 0; x < layer.cols; ++x) row[x][3] = std::min(row[x][3], 1.f);
  }
  return layer;
}

// canvas(roi) = layer + (1 - alpha) canvas(roi), premultiplied "over".
void Over(const cv::Mat& layer, const cv::Rect& roi, cv::Mat& canvas) {
  for (int y = 0; y < roi.height; ++y) {
    const cv::Vec4f* src = layer.ptr<cv::Vec4f>(y);
    cv::Vec3f* dst = canvas.ptr<cv::Vec3f>(roi.y + y) + roi.x;
    for (int x = 0; x < roi.width; ++x) {
      const float keep = 1 - src[x][3];
      for (int c = 0; c < 3; ++c) dst[x][c] = src[x][c] + keep * dst[x][c];
    }
  }
}

// A line kernel from -motion/2 to +motion/2 (image pixels), splatted bilinearly, sum 1.
cv::Mat LineKernel(const Eigen::Vector2d& motion) {
  const int radius = static_cast<int>(std::ceil(motion.norm() / 2)) + 1;
  cv::Mat kernel(2 * radius + 1, 2 * radius + 1, CV_32F, cv::Scalar(0));
  const int samples = static_cast<int>(std::ceil(motion.norm() * 4)) + 1;
  for (int i = 0; i < samples; ++i) {
    const double f = samples == 1 ? 0 : static_cast<double>(i) / (samples - 1) - 0.5;
    const double x = radius + f * motion.x(), y = radius + f * motion.y();
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double dx = x - x0, dy = y - y0;
    kernel.at<float>(y0, x0) += static_cast<float>((1 - dx) * (1 - dy));
    kernel.at<float>(y0, x0 + 1) += static_cast<float>(dx * (1 - dy));
    kernel.at<float>(y0 + 1, x0) += static_cast<float>((1 - dx) * dy);
    kernel.at<float>(y0 + 1, x0 + 1) += static_cast<float>(dx * dy);
  }
  return kernel / cv::sum(kernel)[0];
}

// An occluder: a rectangle of `texture` (premultiplied) rotated by `angle_deg` about its centre.
struct Occluder {
  bool present = false;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double angle_deg = 0;
};

Eigen::Matrix3d OccluderTransform(const Occluder& occluder, const cv::Size& texture) {
  const double a = occluder.angle_deg * kPi / 180;
  Eigen::Matrix3d m;
  m << std::cos(a), -std::sin(a), occluder.centre.x(), std::sin(a), std::cos(a),
      occluder.centre.y(), 0, 0, 1;
  Eigen::Matrix3d to_centre = Eigen::Matrix3d::Identity();
  to_centre(0, 2) = -(texture.width - 1) / 2.0;
  to_centre(1, 2) = -(texture.height - 1) / 2.0;
  return m * to_centre;
}

std::vector<Eigen::Vector2d> TextureOutline(const Eigen::Matrix3d& texture_to_image,
                                            const cv::Size& size) {
  std::vector<Eigen::Vector2d> outline;
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(size.width - 0.5, -0.5),
        Eigen::Vector2d(size.width - 0.5, size.height - 0.5),
        Eigen::Vector2d(-0.5, size.height - 0.5)}) {
    outline.push_back((texture_to_image * corner.homogeneous()).hnormalized());
  }
  return outline;
}

absl::Status CheckOptions(const TrackSceneOptions& o) {
  if (o.frames < 1 || o.frames > kMaxFrames) return Invalid("frames outside [1, 10000]");
  if (o.width < 16 || o.height < 16 || o.width > 8192 || o.height > 8192) {
    return Invalid("image size outside [16, 8192]");
  }
  const double values[] = {o.fx, o.fy, o.distance};
  for (double v : values) {
    if (!std::isfinite(v) || v <= 0) return Invalid("focal lengths and distance must be positive");
  }
  // Below 100 px/m the artwork's strokes and blobs shrink under a pixel; above 20000 a face's
  // texture grows past what a benchmark needs.
  if (!(o.texture_px_per_m >= 100 && o.texture_px_per_m <= 20000)) {
    return Invalid("texture resolution outside [100, 20000] px/m");
  }
  if (!std::isfinite(o.cx) || !std::isfinite(o.cy)) return Invalid("principal point not finite");
  if (o.supersample < 1 || o.supersample > kMaxSupersample) {
    return Invalid("supersample outside [1, 8]");
  }
  if (!(o.noise_sigma >= 0) || !std::isfinite(o.noise_sigma)) return Invalid("negative noise");
  if (!(o.exposure >= 0 && o.exposure <= 1)) return Invalid("exposure outside [0, 1]");
  const double ramps[] = {o.gain_start, o.gain_end, o.offset_start, o.offset_end};
  for (double v : ramps) {
    if (!std::isfinite(v)) return Invalid("illumination ramp not finite");
  }
  if (o.front_face < 0 || o.front_face >= static_cast<int>(o.model.faces.size())) {
    return Invalid("front_face out of range");
  }
  return absl::OkStatus();
}

}  // namespace

std::string_view TrackConditionName(TrackCondition condition) {
  switch (condition) {
    case TrackCondition::kSmooth:
      return "smooth";
    case TrackCondition::kFastMotion:
      return "fast_motion";
    case TrackCondition::kMotionBlur:
      return "motion_blur";
    case TrackCondition::kIllumination:
      return "illumination";
    case TrackCondition::kPartialOcclusion:
      return "partial_occlusion";
    case TrackCondition::kFullOcclusion:
      return "full_occlusion";
  }
  return "unknown";
}

vision::CadModel TeaboxModel() {
  vision::CadModel model;
  model.points = {{0, 0, 0},         {0, 0, -0.08},         {0.165, 0, -0.08}, {0.165, 0, 0},
                  {0.165, 0.068, 0}, {0.165, 0.068, -0.08}, {0, 0.068, -0.08}, {0, 0.068, 0}};
  model.faces = {{0, 1, 2, 3}, {1, 6, 5, 2}, {4, 5, 6, 7},
                 {0, 3, 4, 7}, {5, 4, 3, 2}, {0, 7, 6, 1}};
  return model;
}

absl::StatusOr<TrackSequence> RenderTrackSequence(const TrackSceneOptions& options) {
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  auto faces = LayOutFaces(options.model, options.texture_px_per_m);
  if (!faces.ok()) return faces.status();
  auto camera = vision::PinholeCamera::Create(options.fx, options.fy, options.cx, options.cy, {},
                                              options.width, options.height);
  if (!camera.ok()) return camera.status();
  const Intrinsics k{options.fx, options.fy, options.cx, options.cy};
  const std::vector<Eigen::Vector3d>& points = options.model.points;
  const int n = options.frames;
  const int s = options.supersample;
  const cv::Rect frame_rect(0, 0, options.width, options.height);

  // Textures and backdrop: their streams do not depend on the condition.
  cv::RNG texture_rng = Stream(options.seed, 1);
  std::vector<cv::Mat> textures_bgr, textures;
  for (const Face& face : *faces) {
    textures_bgr.push_back(MakeFaceTexture(texture_rng, face.texture_w, face.texture_h,
                                           options.texture_px_per_m, 90, 220));
    textures.push_back(Premultiplied(textures_bgr.back()));
  }
  cv::RNG backdrop_rng = Stream(options.seed, 2);
  cv::Mat backdrop;
  MakeBackdrop(backdrop_rng, options.width, options.height).convertTo(backdrop, CV_32F);

  Eigen::Vector3d lo = points.front(), hi = points.front();
  for (const Eigen::Vector3d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d centre = (lo + hi) / 2;
  cv::RNG trajectory_rng = Stream(options.seed, 3);
  const Trajectory trajectory(MotionOf(options.condition), trajectory_rng,
                              BaseRotation(options.model, (*faces)[options.front_face]),
                              Eigen::Vector3d(0, 0, options.distance), centre);

  TrackSequence sequence{.name = absl::StrCat(std::string(TrackConditionName(options.condition)),
                                              "_seed", options.seed),
                         .condition = options.condition,
                         .frames = {},
                         .color_frames = {},
                         .gt_poses = {},
                         .visible_fraction = {},
                         .object_visible = {},
                         .camera = *camera,
                         .model = options.model,
                         .face_image = {},
                         .face_image_color = {},
                         .face_corners = {}};
  // Pass 1: poses and where the box lands, which the occluders follow.
  std::vector<std::vector<Eigen::Vector2d>> projected(n);
  std::vector<cv::Rect> box_bounds(n);
  for (int i = 0; i < n; ++i) {
    const vision::SE3 pose = trajectory.At(i);
    for (const Eigen::Vector3d& p : points) {
      const Eigen::Vector3d c = pose * p;
      if (c.z() < kMinDepth) {
        return absl::FailedPreconditionError(absl::StrCat(
            "track scene: frame ", i, " brings a vertex within 5 cm of the camera plane"));
      }
      projected[i].push_back(k.Project(c));
    }
    box_bounds[i] = BoundsOf(projected[i], 0, cv::Rect(-100000, -100000, 200000, 200000));
    sequence.gt_poses.push_back(pose);
  }

  // Occluders: a tilted bar sweeping across the box, or a panel hiding it mid-way.
  cv::RNG occluder_rng = Stream(options.seed, 4);
  cv::Mat occluder_texture;
  std::vector<Occluder> occluders(n);
  const bool partial = options.condition == TrackCondition::kPartialOcclusion;
  const bool full = options.condition == TrackCondition::kFullOcclusion;
  if (partial) {
    const cv::Rect b0 = box_bounds[0];
    const cv::Size bar(std::max(4, static_cast<int>(0.3 * b0.width)),
                       std::max(4, static_cast<int>(1.6 * b0.height)));
    occluder_texture = Premultiplied(
        MakeFaceTexture(occluder_rng, bar.width, bar.height, options.texture_px_per_m, 40, 120));
    const double tilt = occluder_rng.uniform(-15.0, 15.0);
    for (int i = 0; i < n; ++i) {
      const cv::Rect& b = box_bounds[i];
      const double sweep = 0.5 - 0.5 * std::cos(2 * kPi * i / 40.0);
      occluders[i] = {true,
                      Eigen::Vector2d(b.x + bar.width / 2.0 + (b.width - bar.width) * sweep,
                                      b.y + b.height / 2.0),
                      tilt};
    }
  } else if (full) {
    int max_w = 0, max_h = 0;
    for (const cv::Rect& b : box_bounds) {
      max_w = std::max(max_w, b.width);
      max_h = std::max(max_h, b.height);
    }
    const cv::Size panel(max_w + 60, max_h + 60);
    occluder_texture = Premultiplied(MakeFaceTexture(occluder_rng, panel.width, panel.height,
                                                     options.texture_px_per_m, 40, 120));
    const int hide_begin = n / 2 - kHiddenFrames / 2;
    for (int i = std::max(0, hide_begin - kSlideFrames);
         i < std::min(n, hide_begin + kHiddenFrames + kSlideFrames); ++i) {
      const cv::Rect& b = box_bounds[i];
      // Off the box by this much, the panel does not touch it.
      const double away = panel.width / 2.0 + b.width / 2.0 + 2;
      double offset = 0;
      if (i < hide_begin) {
        offset = -away *
                 (1 - static_cast<double>(i - hide_begin + kSlideFrames + 1) / (kSlideFrames + 1));
      } else if (i >= hide_begin + kHiddenFrames) {
        offset =
            away * static_cast<double>(i - hide_begin - kHiddenFrames + 1) / (kSlideFrames + 1);
      }
      occluders[i] = {true, Eigen::Vector2d(b.x + b.width / 2.0 + offset, b.y + b.height / 2.0), 0};
    }
  }

  // A fixed light from the camera's upper left, plus ambient, so neighbouring faces differ.
  const Eigen::Vector3d light = Eigen::Vector3d(0.35, 0.55, 0.75).normalized();
  cv::RNG noise_rng = Stream(options.seed, 5);
  cv::Mat canvas, gray, noise;

  // Pass 2: render.
  for (int i = 0; i < n; ++i) {
    const vision::SE3& pose = sequence.gt_poses[i];
    backdrop.copyTo(canvas);

    // Motion blur: the line the model's centre draws while the shutter is open.
    Eigen::Vector2d blur = Eigen::Vector2d::Zero();
    if (options.condition == TrackCondition::kMotionBlur && options.exposure > 0) {
      const double half = options.exposure / 2;
      blur =
          k.Project(trajectory.At(i + half) * centre) - k.Project(trajectory.At(i - half) * centre);
    }
    const bool blurred = blur.norm() >= 0.5;
    const cv::Mat kernel = blurred ? LineKernel(blur) : cv::Mat();
    const int spill = blurred ? kernel.rows / 2 : 0;

    const cv::Rect roi = BoundsOf(projected[i], 2 + spill, frame_rect);
    cv::Mat box_layer, box_alpha;
    if (!roi.empty()) {
      cv::Mat layer_ss(roi.height * s, roi.width * s, CV_32FC4, cv::Scalar::all(0));
      for (size_t f = 0; f < faces->size(); ++f) {
        const Face& face = (*faces)[f];
        const Eigen::Vector3d a = pose * points[face.corner[0]];
        const Eigen::Vector3d normal = pose.rotation() * face.normal;
        if (normal.dot(a) >= 0) continue;  // back face
        std::array<Eigen::Vector2d, 4> dst;
        std::vector<Eigen::Vector2d> outline;
        for (int c = 0; c < 4; ++c) {
          dst[c] = projected[i][face.corner[c]];
          outline.push_back(dst[c]);
        }
        const double w = face.texture_w - 0.5, h = face.texture_h - 0.5;
        const Eigen::Matrix3d texture_to_image =
            vision::FourPointHomography({Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(w, -0.5),
                         Eigen::Vector2d(w, h), Eigen::Vector2d(-0.5, h)},
                        dst);
        const float shade = static_cast<float>(0.35 + 0.75 * std::max(0.0, -normal.dot(light)));
        WarpInto(textures[f], texture_to_image, outline, roi, s, shade, layer_ss);
      }
      box_layer = Resolve(layer_ss, roi.size());
      cv::extractChannel(box_layer, box_alpha, 3);
      if (blurred) {
        cv::filter2D(box_layer, box_layer, -1, kernel, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
      }
      if (options.render_object) Over(box_layer, roi, canvas);
    }

    double visible = 0, total = 0;
    if (!box_alpha.empty()) total = cv::sum(box_alpha)[0];
    visible = total;
    if (occluders[i].present) {
      const Eigen::Matrix3d to_image = OccluderTransform(occluders[i], occluder_texture.size());
      const std::vector<Eigen::Vector2d> outline =
          TextureOutline(to_image, occluder_texture.size());
      const cv::Rect occ_roi = BoundsOf(outline, 2, frame_rect);
      if (!occ_roi.empty()) {
        // At one texture pixel per image pixel the bilinear warp's one-pixel ramp already
        // anti-aliases the occluder's outline; supersampling it would only cost time.
        cv::Mat occ_layer(occ_roi.size(), CV_32FC4, cv::Scalar::all(0));
        WarpInto(occluder_texture, to_image, outline, occ_roi, 1, 1.f, occ_layer);
        Over(occ_layer, occ_roi, canvas);
        // What of the box the occluder leaves: sum of box alpha * (1 - occluder alpha).
        const cv::Rect both = box_alpha.empty() ? cv::Rect() : roi & occ_roi;
        for (int y = both.y; y < both.y + both.height; ++y) {
          for (int x = both.x; x < both.x + both.width; ++x) {
            visible -= box_alpha.at<float>(y - roi.y, x - roi.x) *
                       occ_layer.at<cv::Vec4f>(y - occ_roi.y, x - occ_roi.x)[3];
          }
        }
      }
    }
    const double fraction = total > 0 ? std::clamp(visible / total, 0.0, 1.0) : 0.0;
    sequence.visible_fraction.push_back(fraction);
    sequence.object_visible.push_back(fraction > 0);

    if (options.condition == TrackCondition::kIllumination) {
      const double t = n > 1 ? static_cast<double>(i) / (n - 1) : 0;
      const double gain = options.gain_start + (options.gain_end - options.gain_start) * t;
      const double offset = options.offset_start + (options.offset_end - options.offset_start) * t;
      canvas.convertTo(canvas, CV_32F, gain, offset);
    }
    cv::cvtColor(canvas, gray, cv::COLOR_BGR2GRAY);
    if (options.noise_sigma > 0) {
      noise.create(gray.size(), CV_32F);
      noise_rng.fill(noise, cv::RNG::NORMAL, 0, options.noise_sigma);
      gray += noise;
    }
    cv::Mat frame;
    gray.convertTo(frame, CV_8U);
    sequence.frames.push_back(std::move(frame));
    if (options.keep_color) {
      if (options.noise_sigma > 0) {
        noise.create(canvas.size(), CV_32FC3);
        noise_rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0),
                       cv::Scalar::all(options.noise_sigma));
        canvas += noise;
      }
      cv::Mat color;
      canvas.convertTo(color, CV_8U);
      sequence.color_frames.push_back(color);
    }
  }

  const Face& front = (*faces)[options.front_face];
  cv::cvtColor(textures_bgr[options.front_face], sequence.face_image, cv::COLOR_BGR2GRAY);
  if (options.keep_color) sequence.face_image_color = textures_bgr[options.front_face];
  for (int c = 0; c < 4; ++c) sequence.face_corners[c] = points[front.corner[c]];
  return sequence;
}

}  // namespace bench
