#include "vision/planar/direct_alignment.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace vision {
namespace {

constexpr int kMinSamples = 64;
constexpr int kMinTemplateSide = 8;
// Tukey's biweight threshold in robust standard deviations (95 % efficiency on Gaussian noise):
// a residual beyond it (an occluder, a highlight) has no weight at all.
constexpr double kTukey = 4.685;
constexpr int kMaxDampingTries = 8;

// The unknowns: the 8 free entries of G (template -> crop, g33 = 1), a gain and an offset.
constexpr int kParams = 10;
using Params = Eigen::Matrix<double, kParams, 1>;

// Value and gradient of `img` (CV_32F) at (x, y), bilinear; false outside [0, cols-1] x [0, rows-1].
bool Sample(const cv::Mat& img, const cv::Mat& gx, const cv::Mat& gy, double x, double y,
            float* value, float* dx, float* dy) {
  if (!(x >= 0 && y >= 0 && x <= img.cols - 1 && y <= img.rows - 1)) return false;
  const int x0 = std::min(static_cast<int>(x), img.cols - 2);
  const int y0 = std::min(static_cast<int>(y), img.rows - 2);
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const auto at = [&](const cv::Mat& m) {
    const float* r0 = m.ptr<float>(y0) + x0;
    const float* r1 = m.ptr<float>(y0 + 1) + x0;
    return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
  };
  *value = at(img);
  *dx = at(gx);
  *dy = at(gy);
  return true;
}

// Tukey's biweight loss and weight with threshold c.
double TukeyLoss(double r, double c) {
  const double u = std::min(1.0, (r / c) * (r / c));
  return c * c / 6 * (1 - (1 - u) * (1 - u) * (1 - u));
}

double TukeyWeight(double r, double c) {
  const double u = (r / c) * (r / c);
  return u >= 1 ? 0 : (1 - u) * (1 - u);
}

Eigen::Matrix3d ToMatrix(const Params& p) {
  Eigen::Matrix3d g;
  g << p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], 1;
  return g;
}

// Zero-mean normalised cross-correlation of two equally long series.
double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  if (n < 2) return 0;
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) ma += a[i] / n, mb += b[i] / n;
  double ab = 0, aa = 0, bb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ab += (a[i] - ma) * (b[i] - mb);
    aa += (a[i] - ma) * (a[i] - ma);
    bb += (b[i] - mb) * (b[i] - mb);
  }
  return aa > 0 && bb > 0 ? ab / std::sqrt(aa * bb) : 0;
}

// One level of the pyramid: the blurred template's strongest-gradient pixels (normalised
// coordinates, value) and the blurred scene crop with its gradients.
struct Level {
  std::vector<Eigen::Vector2d> at;  // normalised template coordinates
  std::vector<float> value;
  cv::Mat scene, gx, gy;
};

// The warped sample i under `p`: scene value minus the photometric model, and its Jacobian row.
struct Residuals {
  std::vector<double> r;
  std::vector<uint8_t> valid;
  int count = 0;
};

Residuals Evaluate(const Level& level, const Params& p, Eigen::MatrixXd* jacobian) {
  Residuals out;
  const size_t n = level.at.size();
  out.r.assign(n, 0);
  out.valid.assign(n, 0);
  if (jacobian) jacobian->setZero(static_cast<Eigen::Index>(n), kParams);
  for (size_t i = 0; i < n; ++i) {
    const double x = level.at[i].x(), y = level.at[i].y();
    const double w = p[6] * x + p[7] * y + 1;
    if (!(w > 1e-9)) continue;
    const double u = (p[0] * x + p[1] * y + p[2]) / w;
    const double v = (p[3] * x + p[4] * y + p[5]) / w;
    float value, dx, dy;
    if (!Sample(level.scene, level.gx, level.gy, u, v, &value, &dx, &dy)) continue;
    out.r[i] = value - (p[8] * level.value[i] + p[9]);
    out.valid[i] = 1;
    ++out.count;
    if (!jacobian) continue;
    auto row = jacobian->row(static_cast<Eigen::Index>(i));
    row[0] = dx * x / w;
    row[1] = dx * y / w;
    row[2] = dx / w;
    row[3] = dy * x / w;
    row[4] = dy * y / w;
    row[5] = dy / w;
    row[6] = -(dx * u + dy * v) * x / w;
    row[7] = -(dx * u + dy * v) * y / w;
    row[8] = -level.value[i];
    row[9] = -1;
  }
  return out;
}

double MedianAbs(const Residuals& res) {
  std::vector<double> a;
  a.reserve(res.count);
  for (size_t i = 0; i < res.r.size(); ++i) {
    if (res.valid[i]) a.push_back(std::abs(res.r[i]));
  }
  if (a.empty()) return 0;
  std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
  return a[a.size() / 2];
}

// Robust cost of `res` with threshold `c`; a sample that left the scene costs as much as an
// outlier, so that leaving the scene is no way to lower it.
double Cost(const Residuals& res, double c) {
  double cost = 0;
  for (size_t i = 0; i < res.r.size(); ++i) cost += TukeyLoss(res.valid[i] ? res.r[i] : c, c);
  return cost;
}

// Gain and offset of the scene against the template at `p`: from gain 1 and the median offset,
// reweighted least squares (Tukey), so that an occluder does not set them.
void FitLight(const Level& level, Params* p) {
  const Residuals first = Evaluate(level, *p, nullptr);
  std::vector<double> offsets;
  for (size_t i = 0; i < first.r.size(); ++i) {
    if (first.valid[i]) offsets.push_back(first.r[i] + ((*p)[8] - 1) * level.value[i] + (*p)[9]);
  }
  if (static_cast<int>(offsets.size()) < kMinSamples) return;
  std::nth_element(offsets.begin(), offsets.begin() + offsets.size() / 2, offsets.end());
  (*p)[8] = 1;
  (*p)[9] = offsets[offsets.size() / 2];
  for (int round = 0; round < 4; ++round) {
    const Residuals res = Evaluate(level, *p, nullptr);
    const double c = kTukey * std::max(1e-4, 1.4826 * MedianAbs(res));
    double st = 0, ss = 0, stt = 0, sts = 0, n = 0;
    for (size_t i = 0; i < res.r.size(); ++i) {
      if (!res.valid[i]) continue;
      const double w = TukeyWeight(res.r[i], c);
      const double t = level.value[i];
      const double s = res.r[i] + (*p)[8] * t + (*p)[9];
      st += w * t, ss += w * s, stt += w * t * t, sts += w * t * s, n += w;
    }
    const double var = n * stt - st * st;
    if (n < kMinSamples || !(var > 1e-12)) return;
    (*p)[8] = (n * sts - st * ss) / var;
    (*p)[9] = (ss - (*p)[8] * st) / n;
  }
}

}  // namespace

absl::StatusOr<DirectAlignment> AlignHomography(const cv::Mat& picture, int model_width,
                                                int model_height, const cv::Mat& scene,
                                                const Homography& h,
                                                const DirectAlignmentOptions& options,
                                                const StopRequested& stop) {
  if (picture.empty() || picture.type() != CV_8UC1 || scene.empty() || scene.type() != CV_8UC1) {
    return absl::InvalidArgumentError("direct alignment needs non-empty 8-bit gray images");
  }
  if (model_width < 1 || model_height < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("model size ", model_width, "x", model_height, " is not positive"));
  }
  const Point2d model_centre{model_width / 2.0, model_height / 2.0};
  Point2d scene_centre;
  if (!Apply(h, model_centre, &scene_centre)) {
    return absl::NotFoundError("the homography puts the model behind the camera");
  }
  const Eigen::Matrix3d model_to_scene =
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(h.data());
  const double scene_per_model = LocalScale(h, model_centre);
  // The template: the picture at no finer than the scene's resolution.
  const double picture_per_model = static_cast<double>(picture.cols) / model_width;
  const double shrink = std::min(1.0, scene_per_model / picture_per_model);
  const cv::Size size(static_cast<int>(std::lround(picture.cols * shrink)),
                      static_cast<int>(std::lround(picture.rows * shrink)));
  if (std::min(size.width, size.height) < kMinTemplateSide) {
    return absl::NotFoundError("the object is too small in the scene to align");
  }
  cv::Mat template_8u, template_image;
  cv::resize(picture, template_8u, size, 0, 0, cv::INTER_AREA);
  template_8u.convertTo(template_image, CV_32F, 1.0 / 255);
  // Template pixel t is model pixel (t + 0.5) / c - 0.5 on each axis, c template pixels per model
  // pixel (cv::resize keeps the outer edges).
  const double cx = static_cast<double>(size.width) / model_width;
  const double cy = static_cast<double>(size.height) / model_height;
  Eigen::Matrix3d template_to_model;
  template_to_model << 1 / cx, 0, 0.5 / cx - 0.5, 0, 1 / cy, 0.5 / cy - 0.5, 0, 0, 1;
  // Normalised template coordinates: the centre at 0, the long side from -1 to 1.
  const double radius = std::max(size.width, size.height) / 2.0;
  Eigen::Matrix3d from_normalised;
  from_normalised << radius, 0, (size.width - 1) / 2.0, 0, radius, (size.height - 1) / 2.0, 0, 0, 1;
  const Eigen::Matrix3d template_to_scene = model_to_scene * template_to_model * from_normalised;
  // The scene crop around the projected template, with room for the coarse blur.
  const double scene_per_template = scene_per_model / std::min(cx, cy);
  const double margin = 3 * options.coarse_blur * std::max(1.0, scene_per_template) + 2;
  double x0 = scene.cols, y0 = scene.rows, x1 = 0, y1 = 0;
  for (const auto& [x, y] : std::array<std::array<double, 2>, 4>{{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}}) {
    const Eigen::Vector3d q = template_to_scene *
                              Eigen::Vector3d(x * (size.width - 1) / 2.0 / radius,
                                              y * (size.height - 1) / 2.0 / radius, 1);
    if (!(q.z() > 0)) return absl::NotFoundError("the homography puts the model behind the camera");
    x0 = std::min(x0, q.x() / q.z()), x1 = std::max(x1, q.x() / q.z());
    y0 = std::min(y0, q.y() / q.z()), y1 = std::max(y1, q.y() / q.z());
  }
  const cv::Rect crop_box = cv::Rect(cv::Point(static_cast<int>(std::floor(x0 - margin)),
                                               static_cast<int>(std::floor(y0 - margin))),
                                     cv::Point(static_cast<int>(std::ceil(x1 + margin)) + 1,
                                               static_cast<int>(std::ceil(y1 + margin)) + 1)) &
                            cv::Rect(0, 0, scene.cols, scene.rows);
  if (crop_box.width < kMinTemplateSide || crop_box.height < kMinTemplateSide) {
    return absl::NotFoundError("the object is outside the scene");
  }
  cv::Mat crop;
  scene(crop_box).convertTo(crop, CV_32F, 1.0 / 255);
  Eigen::Matrix3d to_crop = Eigen::Matrix3d::Identity();
  to_crop(0, 2) = -crop_box.x;
  to_crop(1, 2) = -crop_box.y;
  Eigen::Matrix3d g = to_crop * template_to_scene;
  g /= g(2, 2);
  Params p;
  p << g(0, 0), g(0, 1), g(0, 2), g(1, 0), g(1, 1), g(1, 2), g(2, 0), g(2, 1), 1, 0;
  const Params start = p;

  // The corners of the template in crop pixels under `q`, to measure how far a step moves it.
  const auto corners = [&](const Params& q) {
    std::array<Eigen::Vector2d, 4> out;
    const Eigen::Matrix3d gq = ToMatrix(q);
    int i = 0;
    for (const auto& [x, y] : std::array<std::array<double, 2>, 4>{{{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}}) {
      const Eigen::Vector3d c = gq * Eigen::Vector3d(x, y, 1);
      out[i++] = c.hnormalized();
    }
    return out;
  };

  Level level;
  for (const double blur : {options.coarse_blur, options.fine_blur}) {
    if (stop && stop()) return absl::CancelledError("alignment was cancelled");
    cv::Mat t, tx, ty;
    cv::GaussianBlur(template_image, t, cv::Size(), blur, blur, cv::BORDER_REPLICATE);
    cv::Sobel(t, tx, CV_32F, 1, 0, 3, 1.0 / 8);
    cv::Sobel(t, ty, CV_32F, 0, 1, 3, 1.0 / 8);
    const double scene_blur = std::max(0.5, blur * scene_per_template);
    cv::GaussianBlur(crop, level.scene, cv::Size(), scene_blur, scene_blur, cv::BORDER_REPLICATE);
    cv::Sobel(level.scene, level.gx, CV_32F, 1, 0, 3, 1.0 / 8);
    cv::Sobel(level.scene, level.gy, CV_32F, 0, 1, 3, 1.0 / 8);
    // The strongest gradients of the template, off its outermost pixels.
    std::vector<std::pair<float, int>> strength;
    for (int y = 1; y < t.rows - 1; ++y) {
      for (int x = 1; x < t.cols - 1; ++x) {
        const float gx = tx.at<float>(y, x), gy = ty.at<float>(y, x);
        strength.emplace_back(gx * gx + gy * gy, y * t.cols + x);
      }
    }
    const size_t keep = std::min(strength.size(), static_cast<size_t>(std::max(0, options.max_samples)));
    std::nth_element(strength.begin(), strength.begin() + keep, strength.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    level.at.clear();
    level.value.clear();
    for (size_t i = 0; i < keep; ++i) {
      if (!(strength[i].first > 0)) continue;
      const int x = strength[i].second % t.cols, y = strength[i].second / t.cols;
      level.at.emplace_back((x - (t.cols - 1) / 2.0) / radius, (y - (t.rows - 1) / 2.0) / radius);
      level.value.push_back(t.at<float>(y, x));
    }
    if (static_cast<int>(level.at.size()) < kMinSamples) {
      return absl::NotFoundError("the model's picture has too little texture to align");
    }
    FitLight(level, &p);
    double damping = 1e-3;
    Eigen::MatrixXd jacobian;
    Residuals res = Evaluate(level, p, &jacobian);
    for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
      if (stop && stop()) return absl::CancelledError("alignment was cancelled");
      if (res.count < kMinSamples) {
        return absl::NotFoundError("too little of the model's picture is in the scene to align");
      }
      const double c = kTukey * std::max(1e-4, 1.4826 * MedianAbs(res));
      Eigen::Matrix<double, kParams, kParams> normal = Eigen::Matrix<double, kParams, kParams>::Zero();
      Params gradient = Params::Zero();
      for (size_t i = 0; i < res.r.size(); ++i) {
        if (!res.valid[i]) continue;
        const double weight = TukeyWeight(res.r[i], c);
        const auto row = jacobian.row(static_cast<Eigen::Index>(i)).transpose();
        normal.selfadjointView<Eigen::Lower>().rankUpdate(row, weight);
        gradient += weight * res.r[i] * row;
      }
      normal.triangularView<Eigen::StrictlyUpper>() = normal.transpose();
      const double cost = Cost(res, c);
      // A trial is evaluated with its Jacobian, so that an accepted one is the next iteration's.
      bool stepped = false;
      Params next = p;
      Eigen::MatrixXd next_jacobian;
      Residuals next_res;
      for (int attempt = 0; attempt < kMaxDampingTries && !stepped; ++attempt) {
        Eigen::Matrix<double, kParams, kParams> damped = normal;
        damped.diagonal() *= 1 + damping;
        const Params step = damped.ldlt().solve(-gradient);
        next = p + step;
        if (step.allFinite()) {
          next_res = Evaluate(level, next, &next_jacobian);
          stepped = Cost(next_res, c) < cost;
        }
        damping = stepped ? std::max(1e-7, damping / 10) : damping * 10;
      }
      if (!stepped) break;
      const auto before = corners(p), after = corners(next);
      p = next;
      res = std::move(next_res);
      jacobian = std::move(next_jacobian);
      double moved = 0;
      for (int i = 0; i < 4; ++i) moved = std::max(moved, (before[i] - after[i]).norm());
      if (moved < options.converged_px) break;
    }
  }
  // Correlation before and after, over the fine level's samples inside the scene at both.
  const Residuals first = Evaluate(level, start, nullptr);
  const Residuals last = Evaluate(level, p, nullptr);
  std::vector<double> tv, s0, s1;
  for (size_t i = 0; i < level.at.size(); ++i) {
    if (!first.valid[i] || !last.valid[i]) continue;
    tv.push_back(level.value[i]);
    s0.push_back(first.r[i] + start[8] * level.value[i] + start[9]);
    s1.push_back(last.r[i] + p[8] * level.value[i] + p[9]);
  }
  DirectAlignment result;
  result.correlation_before = Correlation(tv, s0);
  result.correlation_after = Correlation(tv, s1);
  Eigen::Matrix3d refined = to_crop.inverse() * ToMatrix(p) * from_normalised.inverse() *
                            template_to_model.inverse();
  refined /= refined(2, 2);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) result.h[r * 3 + c] = refined(r, c);
  }
  return result;
}

}  // namespace vision
