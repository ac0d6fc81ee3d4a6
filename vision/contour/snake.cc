#include "vision/contour/snake.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"

namespace vision {

namespace {

absl::Status CheckSnakeOptions(const SnakeOptions& o) {
  if (!(o.spacing_px > 0) || o.min_points < 4 || o.max_points < o.min_points) {
    return absl::InvalidArgumentError("snake spacing must be > 0, 4 <= min_points <= max_points");
  }
  if (!(o.edge_sigma_px > 0)) return absl::InvalidArgumentError("edge_sigma_px must be > 0");
  if (!(o.continuity >= 0 && o.curvature >= 0 && o.image >= 0 && o.balloon >= 0 &&
        o.min_edge >= 0)) {
    return absl::InvalidArgumentError("snake weights and min_edge must be >= 0");
  }
  if (o.max_iterations < 1 || !(o.stop_moved_fraction >= 0) || !(o.kass_step > 0)) {
    return absl::InvalidArgumentError(
        "max_iterations must be >= 1, stop_moved_fraction >= 0, kass_step > 0");
  }
  return absl::OkStatus();
}

// Bilinear sample of a CV_32F image at a point inside it.
float Sample(const cv::Mat& m, double x, double y) {
  const int x0 = std::clamp(static_cast<int>(x), 0, m.cols - 2);
  const int y0 = std::clamp(static_cast<int>(y), 0, m.rows - 2);
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const float* r0 = m.ptr<float>(y0);
  const float* r1 = m.ptr<float>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
         fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

// Gradient magnitude of the smoothed image, gray levels per pixel.
cv::Mat GradientMagnitude(const cv::Mat& gray, double sigma) {
  cv::Mat smooth, dx, dy, magnitude;
  gray.convertTo(smooth, CV_32F);
  cv::GaussianBlur(smooth, smooth, cv::Size(), sigma, sigma, cv::BORDER_REPLICATE);
  cv::Sobel(smooth, dx, CV_32F, 1, 0, 3, 1.0 / 8, 0, cv::BORDER_REPLICATE);
  cv::Sobel(smooth, dy, CV_32F, 0, 1, 3, 1.0 / 8, 0, cv::BORDER_REPLICATE);
  cv::magnitude(dx, dy, magnitude);
  return magnitude;
}

double SignedArea(const std::vector<cv::Point2d>& p) {
  double a = 0;
  for (size_t i = 0, j = p.size() - 1; i < p.size(); j = i++) {
    a += p[j].x * p[i].y - p[i].x * p[j].y;
  }
  return a / 2;
}

// Unit normals pointing into the contour.
std::vector<cv::Point2d> InwardNormals(const std::vector<cv::Point2d>& p) {
  const double sign = SignedArea(p) >= 0 ? 1 : -1;
  const size_t n = p.size();
  std::vector<cv::Point2d> normals(n);
  for (size_t i = 0; i < n; ++i) {
    const cv::Point2d t = p[(i + 1) % n] - p[(i + n - 1) % n];
    const double length = std::hypot(t.x, t.y);
    normals[i] = length > 0 ? sign * cv::Point2d(-t.y, t.x) / length : cv::Point2d(0, 0);
  }
  return normals;
}

double Clamp(double v, double hi) { return std::clamp(v, 0.0, hi); }

// Williams-Shah passes: every point in turn moves to the lowest-energy position of its 3x3
// neighbourhood given its neighbours' current positions.
int GreedyPasses(const cv::Mat& edge, const SnakeOptions& o, std::vector<cv::Point2d>& v) {
  const int n = static_cast<int>(v.size());
  const double w = edge.cols - 1, h = edge.rows - 1;
  int pass = 0;
  while (pass < o.max_iterations) {
    ++pass;
    double mean_spacing = 0;
    for (int i = 0; i < n; ++i) mean_spacing += cv::norm(v[(i + 1) % n] - v[i]);
    mean_spacing /= n;
    const std::vector<cv::Point2d> normals = InwardNormals(v);
    int moved = 0;
    for (int i = 0; i < n; ++i) {
      const cv::Point2d prev = v[(i + n - 1) % n], next = v[(i + 1) % n];
      double cont[9], curv[9], img[9], balloon[9];
      cv::Point2d candidate[9];
      double max_cont = 0, max_curv = 0, min_img = 1e30, max_img = -1e30;
      for (int k = 0; k < 9; ++k) {
        const cv::Point2d p(Clamp(v[i].x + k % 3 - 1, w), Clamp(v[i].y + k / 3 - 1, h));
        candidate[k] = p;
        const double gap = mean_spacing - cv::norm(p - prev);
        cont[k] = gap * gap;
        const cv::Point2d bend = prev - 2 * p + next;
        curv[k] = bend.dot(bend);
        img[k] = Sample(edge, p.x, p.y);
        balloon[k] = -(p - v[i]).dot(normals[i]);
        max_cont = std::max(max_cont, cont[k]);
        max_curv = std::max(max_curv, curv[k]);
        min_img = std::min(min_img, img[k]);
        max_img = std::max(max_img, img[k]);
      }
      // Edge strength relative to the neighbourhood's, but never stretched beyond min_edge:
      // a neighbourhood of noise stays flat and the balloon moves the point on.
      const double img_range = std::max(max_img - min_img, std::max(o.min_edge, 1e-6));
      int best = 4;
      double best_energy = 1e30;
      for (int k = 0; k < 9; ++k) {
        const double e = o.continuity * (max_cont > 0 ? cont[k] / max_cont : 0) +
                         o.curvature * (max_curv > 0 ? curv[k] / max_curv : 0) -
                         o.image * (img[k] - min_img) / img_range + o.balloon * balloon[k];
        if (e < best_energy - 1e-12) best_energy = e, best = k;
      }
      if (best != 4 && candidate[best] != v[i]) {
        v[i] = candidate[best];
        ++moved;
      }
    }
    if (moved < o.stop_moved_fraction * n) break;
  }
  return pass;
}

// Semi-implicit Kass steps: (A + I / step) x' = x / step + f(x), A the cyclic pentadiagonal
// matrix of the elasticity (continuity) and rigidity (curvature) forces.
int KassSteps(const cv::Mat& edge, const SnakeOptions& o, std::vector<cv::Point2d>& v) {
  const int n = static_cast<int>(v.size());
  const double a = o.continuity, b = o.curvature, g = 1.0 / o.kass_step;
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    m(i, (i + n - 2) % n) += b;
    m(i, (i + n - 1) % n) += -a - 4 * b;
    m(i, i) += 2 * a + 6 * b + g;
    m(i, (i + 1) % n) += -a - 4 * b;
    m(i, (i + 2) % n) += b;
  }
  const Eigen::MatrixXd inverse = m.inverse();
  // The image force climbs the edge strength, scaled so that its steepest climb is 1: `image`
  // is then its largest pull, in the units of the balloon's.
  cv::Mat fx, fy, slope;
  cv::Sobel(edge, fx, CV_32F, 1, 0, 3, 1.0 / 8);
  cv::Sobel(edge, fy, CV_32F, 0, 1, 3, 1.0 / 8);
  cv::magnitude(fx, fy, slope);
  double max_slope = 0;
  cv::minMaxLoc(slope, nullptr, &max_slope);
  if (max_slope > 0) {
    fx *= 1 / max_slope;
    fy *= 1 / max_slope;
  }
  const double w = edge.cols - 1, h = edge.rows - 1;
  Eigen::VectorXd x(n), y(n), bx(n), by(n);
  for (int i = 0; i < n; ++i) x(i) = v[i].x, y(i) = v[i].y;
  int step = 0;
  while (step < o.max_iterations) {
    ++step;
    const std::vector<cv::Point2d> normals = InwardNormals(v);
    for (int i = 0; i < n; ++i) {
      bx(i) = g * x(i) + o.image * Sample(fx, x(i), y(i)) + o.balloon * normals[i].x;
      by(i) = g * y(i) + o.image * Sample(fy, x(i), y(i)) + o.balloon * normals[i].y;
    }
    const Eigen::VectorXd nx = inverse * bx, ny = inverse * by;
    double largest = 0;
    for (int i = 0; i < n; ++i) {
      const cv::Point2d p(Clamp(nx(i), w), Clamp(ny(i), h));
      largest = std::max(largest, cv::norm(p - v[i]));
      v[i] = p;
      x(i) = p.x, y(i) = p.y;
    }
    if (largest < 0.05) break;
  }
  return step;
}

}  // namespace

std::vector<cv::Point2d> ResampleClosed(const std::vector<cv::Point2d>& polygon,
                                        double spacing_px, int min_points, int max_points) {
  const size_t n = polygon.size();
  std::vector<double> cumulative(n + 1, 0);
  for (size_t i = 0; i < n; ++i) {
    cumulative[i + 1] = cumulative[i] + cv::norm(polygon[(i + 1) % n] - polygon[i]);
  }
  const double perimeter = cumulative[n];
  if (n == 0 || perimeter <= 0) return polygon;
  const int count = std::clamp(static_cast<int>(std::lround(perimeter / spacing_px)), min_points,
                               max_points);
  std::vector<cv::Point2d> out;
  out.reserve(count);
  size_t segment = 0;
  for (int k = 0; k < count; ++k) {
    const double s = perimeter * k / count;
    while (cumulative[segment + 1] < s) ++segment;
    const double length = cumulative[segment + 1] - cumulative[segment];
    const double t = length > 0 ? (s - cumulative[segment]) / length : 0;
    out.push_back(polygon[segment] + t * (polygon[(segment + 1) % n] - polygon[segment]));
  }
  return out;
}

absl::StatusOr<SnakeResult> FitSnake(const cv::Mat& gray, const std::vector<cv::Point2d>& initial,
                                     const SnakeOptions& options) {
  if (absl::Status s = CheckSnakeOptions(options); !s.ok()) return s;
  if (gray.empty() || gray.type() != CV_8UC1 || gray.cols < 2 || gray.rows < 2) {
    return absl::InvalidArgumentError("snake image must be a non-empty CV_8UC1 of 2x2 or more");
  }
  if (initial.size() < 3) return absl::InvalidArgumentError("a snake needs 3 or more points");
  for (const cv::Point2d& p : initial) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      return absl::InvalidArgumentError("snake points must be finite");
    }
  }

  const cv::Mat magnitude = GradientMagnitude(gray, options.edge_sigma_px);
  // Gradients below min_edge are noise: the energy only sees what exceeds it.
  cv::Mat edge;
  cv::subtract(magnitude, cv::Scalar(options.min_edge), edge);
  cv::max(edge, 0, edge);

  SnakeResult result;
  result.points = ResampleClosed(initial, options.spacing_px, options.min_points,
                                 options.max_points);
  const double w = gray.cols - 1, h = gray.rows - 1;
  for (cv::Point2d& p : result.points) p = cv::Point2d(Clamp(p.x, w), Clamp(p.y, h));
  result.iterations = options.method == SnakeMethod::kGreedy
                          ? GreedyPasses(edge, options, result.points)
                          : KassSteps(edge, options, result.points);
  int on_edge = 0;
  for (const cv::Point2d& p : result.points) {
    on_edge += Sample(magnitude, p.x, p.y) >= options.min_edge;
  }
  result.edge_fraction = on_edge / static_cast<double>(result.points.size());
  result.area_px = std::abs(SignedArea(result.points));
  return result;
}

ContourTracker::ContourTracker(ContourTrackerOptions options) : options_(std::move(options)) {}

void ContourTracker::Reset() {
  state_ = ContourState::kSearching;
  input_size_ = cv::Size();
  previous_.release();
  contour_.clear();
  area_ = 0;
  velocity_ = cv::Point2d(0, 0);
}

namespace {

cv::Point2d Centroid(const std::vector<cv::Point2d>& p) {
  cv::Point2d c(0, 0);
  for (const cv::Point2d& q : p) c += q;
  return c / static_cast<double>(p.size());
}

}  // namespace

absl::StatusOr<ContourStep> ContourTracker::Step(const cv::Mat& gray, const StopRequested& stop) {
  const ContourTrackerOptions& o = options_;
  if (absl::Status s = CheckSnakeOptions(o.snake); !s.ok()) return s;
  if (!(o.expand_px >= 0) || !(o.min_edge_fraction >= 0 && o.min_edge_fraction <= 1) ||
      !(o.max_area_growth > 1)) {
    return absl::InvalidArgumentError(
        "expand_px must be >= 0, min_edge_fraction in [0, 1], max_area_growth > 1");
  }
  if (gray.empty() || gray.type() != CV_8UC1 || gray.cols < 16 || gray.rows < 16) {
    return absl::InvalidArgumentError("frames must be CV_8UC1 of at least 16x16");
  }
  if (!previous_.empty() && gray.size() != input_size_) {
    return absl::InvalidArgumentError("frame size changed within the stream");
  }
  if (stop && stop()) return absl::CancelledError("contour tracking cancelled");

  const int res = o.attention.resolution;
  if (res < 16 || res > 1024) {
    return absl::InvalidArgumentError("attention resolution must be in [16, 1024]");
  }
  const cv::Mat working = ResampleToWorking(gray, res);
  const double sx = gray.cols / static_cast<double>(res);
  const double sy = gray.rows / static_cast<double>(res);
  const double min_area = o.attention.min_region_fraction * res * res;
  auto accepted = [&](const SnakeResult& r) {
    return r.edge_fraction >= o.min_edge_fraction && r.area_px >= std::max(min_area, 1.0);
  };

  ContourStep step;
  ContourState state = state_;
  std::vector<cv::Point2d> contour;
  double area = 0;
  cv::Point2d velocity(0, 0);
  if (!contour_.empty()) {
    std::vector<cv::Point2d> predicted = contour_;
    const std::vector<cv::Point2d> normals = InwardNormals(predicted);
    for (size_t i = 0; i < predicted.size(); ++i) {
      predicted[i] += (o.constant_velocity ? velocity_ : cv::Point2d(0, 0)) -
                      o.expand_px * normals[i];
    }
    absl::StatusOr<SnakeResult> fit = FitSnake(working, predicted, o.snake);
    if (!fit.ok()) return fit.status();
    step.snake_iterations = fit->iterations;
    if (accepted(*fit) && fit->area_px <= o.max_area_growth * area_) {
      velocity = Centroid(fit->points) - Centroid(contour_);
      contour = std::move(fit->points);
      area = fit->area_px;
      step.quality = fit->edge_fraction;
    } else {
      state = ContourState::kLost;
    }
  }
  if (contour.empty() && !previous_.empty()) {
    absl::StatusOr<AttentionResult> attention =
        FindMovingRegionInWorking(previous_, working, gray.size(), o.attention);
    if (!attention.ok()) return attention.status();
    step.attention_ran = true;
    if (attention->found) {
      std::vector<cv::Point2d> initial;
      for (const cv::Point2d& p : attention->polygon) {
        initial.emplace_back((p.x + 0.5) / sx - 0.5, (p.y + 0.5) / sy - 0.5);
      }
      if (initial.size() >= 3) {
        absl::StatusOr<SnakeResult> fit = FitSnake(working, initial, o.snake);
        if (!fit.ok()) return fit.status();
        step.snake_iterations += fit->iterations;
        if (accepted(*fit)) {
          contour = std::move(fit->points);
          area = fit->area_px;
          step.quality = fit->edge_fraction;
        }
      }
      if (contour.empty()) step.region = attention->box;
    }
  }

  if (!contour.empty()) {
    state = ContourState::kTracking;
    step.contour.reserve(contour.size());
    for (const cv::Point2d& p : contour) {
      step.contour.emplace_back((p.x + 0.5) * sx - 0.5, (p.y + 0.5) * sy - 0.5);
    }
    std::vector<cv::Point2f> corners(step.contour.begin(), step.contour.end());
    step.region = cv::boundingRect(corners) & cv::Rect(0, 0, gray.cols, gray.rows);
  } else if (state == ContourState::kTracking) {
    state = ContourState::kLost;
  }
  step.state = state;
  state_ = state;
  contour_ = std::move(contour);
  area_ = area;
  velocity_ = velocity;
  previous_ = working;
  input_size_ = gray.size();
  return step;
}

}  // namespace vision
