#include "vision/views/views_matcher.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <queue>

#include "absl/status/status.h"

namespace vision {
namespace {

using Matrix26d = Eigen::Matrix<double, 2, 6>;

constexpr double kMinDepth = 1e-9;
// Below this extra sigma (fraction of the pixel sigma) annealing is over.
constexpr double kAnnealingEnd = 0.05;
// Refinement stops once annealed and the pose moves less than this (twist norm).
constexpr double kConverged = 1e-10;

struct Hypothesis {
  int votes = 0;
  Eigen::Matrix3d rotation;
  Eigen::Vector3d centre;  // camera-frame position of the model's centroid
  bool operator>(const Hypothesis& o) const { return votes > o.votes; }
};

struct Context {
  const ViewsModel& model;
  const PinholeCamera& camera;
  std::span<const Eigen::Vector2d> points;
  const ViewsMatchOptions& options;
  Eigen::Vector3d centroid;
  double radius = 0;
  double log_background = 0;
};

// One E-step (and optionally the Gauss-Newton step of the M-step) at `pose` with the projected
// covariances inflated by extra^2: returns the log-likelihood ratio against the background only.
double EmStep(const Context& c, const SE3& pose, double extra2, Vector6d* step, double* explained) {
  const ViewsModel& m = c.model;
  const size_t n = m.features.size();
  const double sigma2 = m.pixel_sigma * m.pixel_sigma + extra2;
  struct Proj {
    bool visible = false;
    Eigen::Vector2d mean;
    Matrix26d pose_jacobian;
    Eigen::Matrix2d information;
    double log_weight_norm = 0;
  };
  std::vector<Proj> proj(n);
  for (size_t i = 0; i < n; ++i) {
    const ViewsFeature& f = m.features[i];
    const Eigen::Vector3d x = pose * f.mean;
    if (x.z() <= kMinDepth || f.weight <= 0) continue;
    Proj& p = proj[i];
    p.visible = true;
    p.mean = c.camera.Project(x);
    const Eigen::Matrix<double, 2, 3> jp = c.camera.ProjectJacobian(x);
    p.pose_jacobian.leftCols<3>() = jp;
    p.pose_jacobian.rightCols<3>() = -jp * Hat(x);
    const Eigen::Matrix<double, 2, 3> ja = jp * pose.rotation();
    const Eigen::Matrix2d s =
        ja * f.covariance * ja.transpose() + sigma2 * Eigen::Matrix2d::Identity();
    p.information = s.inverse();
    p.log_weight_norm =
        std::log(f.weight) - std::log(2 * std::numbers::pi) - 0.5 * std::log(s.determinant());
  }
  Matrix6d h = Matrix6d::Zero();
  Vector6d g = Vector6d::Zero();
  double ratio = 0, feature_share = 0;
  std::vector<double> logp(n + 1);
  const double log_bg = std::log(m.background_weight) + c.log_background;
  for (const Eigen::Vector2d& u : c.points) {
    logp[n] = m.background_weight > 0 ? log_bg : -std::numeric_limits<double>::infinity();
    double best = logp[n];
    for (size_t i = 0; i < n; ++i) {
      if (!proj[i].visible) {
        logp[i] = -std::numeric_limits<double>::infinity();
        continue;
      }
      const Eigen::Vector2d d = u - proj[i].mean;
      logp[i] = proj[i].log_weight_norm - 0.5 * d.dot(proj[i].information * d);
      best = std::max(best, logp[i]);
    }
    if (!std::isfinite(best)) continue;
    double sum = 0;
    for (double l : logp) sum += std::exp(l - best);
    const double log_sum = best + std::log(sum);
    ratio += log_sum - c.log_background;
    for (size_t i = 0; i < n; ++i) {
      const double r = std::exp(logp[i] - log_sum);
      if (r < 1e-12) continue;
      feature_share += r;
      if (step == nullptr) continue;
      const Eigen::Matrix<double, 6, 2> at_info =
          proj[i].pose_jacobian.transpose() * proj[i].information;
      h += r * at_info * proj[i].pose_jacobian;
      g += r * at_info * (u - proj[i].mean);
    }
  }
  if (step != nullptr) {
    // Levenberg damping keeps the step defined when few points are explained.
    const double damping = 1e-9 * h.trace() + 1e-12;
    *step = (h + damping * Matrix6d::Identity()).ldlt().solve(g);
    if (!step->allFinite()) step->setZero();
  }
  if (explained != nullptr) *explained = feature_share;
  return ratio;
}

ViewsDetection Refine(const Context& c, const Hypothesis& start) {
  SE3 pose(start.rotation, start.centre - start.rotation * c.centroid);
  const double projected_px = 2 * c.radius * c.camera.fx() / start.centre.z();
  double extra = c.options.annealing_start_fraction * projected_px;
  const double end = kAnnealingEnd * c.model.pixel_sigma;
  for (int it = 0; it < c.options.max_refine_iterations; ++it) {
    Vector6d step;
    EmStep(c, pose, extra * extra, &step, nullptr);
    pose = SE3::Exp(step) * pose;
    pose = SE3(NearestRotation(pose.rotation()), pose.translation());
    if (extra == 0 && step.norm() < kConverged) break;
    extra = extra * c.options.annealing_decay < end ? 0 : extra * c.options.annealing_decay;
  }
  ViewsDetection out;
  out.camera_from_object = pose;
  out.score = EmStep(c, pose, 0, nullptr, &out.explained_points);
  if (!std::isfinite(out.score)) out.score = -std::numeric_limits<double>::infinity();
  return out;
}

// The best-voted hypotheses of the rotation grid x depth levels: for each, every (feature, point)
// pair votes for the image position of the centroid that would put the feature on the point.
absl::StatusOr<std::vector<Hypothesis>> Search(const Context& c, const StopRequested& stop) {
  const ViewsMatchOptions& o = c.options;
  std::vector<Eigen::Vector2d> normalised;
  normalised.reserve(c.points.size());
  for (const Eigen::Vector2d& p : c.points) normalised.push_back(c.camera.Unproject(p));
  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const Eigen::Vector2d& n : normalised) lo = lo.cwiseMin(n), hi = hi.cwiseMax(n);
  std::vector<double> depths;
  const double far = c.model.max_depth * o.depth_margin;
  for (double z = c.model.min_depth / o.depth_margin; z <= far * (1 + 1e-9);
       z *= o.depth_step_ratio)
    depths.push_back(z);
  std::vector<Eigen::Vector3d> offsets;  // features about the centroid
  for (const ViewsFeature& f : c.model.features) offsets.push_back(f.mean - c.centroid);
  std::priority_queue<Hypothesis, std::vector<Hypothesis>, std::greater<Hypothesis>> best;
  std::vector<int> grid;
  std::vector<int> touched;
  const double golden = std::numbers::pi * (3 - std::sqrt(5.0));
  for (int di = 0; di < o.view_directions; ++di) {
    if (stop && stop()) return absl::CancelledError("matching cancelled");
    const double z = 1 - 2 * (di + 0.5) / o.view_directions;
    const double rxy = std::sqrt(std::max(0.0, 1 - z * z));
    const Eigen::Vector3d d(rxy * std::cos(golden * di), rxy * std::sin(golden * di), z);
    for (int ri = 0; ri < o.roll_steps; ++ri) {
      const Eigen::Matrix3d rotation = LookAtRotation(d, 2 * std::numbers::pi * ri / o.roll_steps);
      std::vector<Eigen::Vector3d> rotated;
      rotated.reserve(offsets.size());
      for (const Eigen::Vector3d& q : offsets) rotated.push_back(rotation * q);
      for (double depth : depths) {
        const double cell = o.hough_cell_fraction * 2 * c.radius / depth;
        const Eigen::Vector2d origin = lo - Eigen::Vector2d::Constant(2 * c.radius / depth);
        const int w =
            static_cast<int>((hi.x() - origin.x()) / cell + 2 * 2 * c.radius / depth / cell) + 2;
        const int hgt =
            static_cast<int>((hi.y() - origin.y()) / cell + 2 * 2 * c.radius / depth / cell) + 2;
        if (grid.size() < static_cast<size_t>(w) * hgt)
          grid.assign(static_cast<size_t>(w) * hgt, 0);
        int top = 0, top_cell = -1;
        for (const Eigen::Vector3d& q : rotated) {
          if (depth + q.z() <= kMinDepth) continue;
          const Eigen::Vector2d shift = q.head<2>() / (depth + q.z());
          for (const Eigen::Vector2d& n : normalised) {
            const Eigen::Vector2d v = (n - shift - origin) / cell;
            const int x = static_cast<int>(std::floor(v.x())),
                      y = static_cast<int>(std::floor(v.y()));
            if (x < 1 || y < 1 || x >= w - 1 || y >= hgt - 1) continue;
            const int index = y * w + x;
            if (grid[index]++ == 0) touched.push_back(index);
            // The four 2 x 2 blocks holding this cell; a block is named by its top-left cell.
            for (int by = y - 1; by <= y; ++by) {
              for (int bx = x - 1; bx <= x; ++bx) {
                const int b = by * w + bx;
                const int sum = grid[b] + grid[b + 1] + grid[b + w] + grid[b + w + 1];
                if (sum > top) top = sum, top_cell = b;
              }
            }
          }
        }
        for (int index : touched) grid[index] = 0;
        touched.clear();
        if (top_cell < 0) continue;
        if (static_cast<int>(best.size()) >= o.refined_hypotheses && top <= best.top().votes)
          continue;
        const Eigen::Vector2d centre =
            origin + cell * Eigen::Vector2d(top_cell % w + 1, top_cell / w + 1);
        best.push({top, rotation, depth * Eigen::Vector3d(centre.x(), centre.y(), 1)});
        if (static_cast<int>(best.size()) > o.refined_hypotheses) best.pop();
      }
    }
  }
  std::vector<Hypothesis> out;
  while (!best.empty()) out.push_back(best.top()), best.pop();
  std::reverse(out.begin(), out.end());
  return out;
}

absl::Status CheckOptions(const ViewsMatchOptions& o) {
  const bool ok = o.view_directions >= 1 && o.roll_steps >= 1 && o.depth_step_ratio > 1 &&
                  o.depth_margin >= 1 && o.hough_cell_fraction > 0 && o.refined_hypotheses >= 1 &&
                  o.annealing_start_fraction >= 0 && o.annealing_decay > 0 &&
                  o.annealing_decay < 1 && o.max_refine_iterations >= 1 &&
                  std::isfinite(o.decision_threshold);
  return ok ? absl::OkStatus() : absl::InvalidArgumentError("views match options out of range");
}

}  // namespace

absl::StatusOr<ViewsDetection> MatchViewsModel(const ViewsModel& model, const PinholeCamera& camera,
                                               std::span<const Eigen::Vector2d> points,
                                               const ViewsMatchOptions& options,
                                               const StopRequested& stop) {
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  if (model.features.empty()) return absl::InvalidArgumentError("views model has no features");
  if (!(model.min_depth > 0) || !(model.max_depth >= model.min_depth) || !(model.pixel_sigma > 0)) {
    return absl::InvalidArgumentError("views model has no valid depth range or pixel sigma");
  }
  for (const Eigen::Vector2d& p : points) {
    if (!p.allFinite()) return absl::InvalidArgumentError("non-finite image point");
  }
  ViewsDetection none;
  if (points.empty()) return none;
  Context c{model, camera, points, options, Eigen::Vector3d::Zero(), 0, 0};
  c.centroid.setZero();
  double weight = 0;
  for (const ViewsFeature& f : model.features) c.centroid += f.weight * f.mean, weight += f.weight;
  c.centroid = weight > 0 ? Eigen::Vector3d(c.centroid / weight) : model.features[0].mean;
  for (const ViewsFeature& f : model.features)
    c.radius = std::max(c.radius, (f.mean - c.centroid).norm());
  c.radius = std::max(c.radius, 1e-6 * model.size + 1e-12);
  c.log_background = -std::log(static_cast<double>(camera.width()) * camera.height());
  absl::StatusOr<std::vector<Hypothesis>> hypotheses = Search(c, stop);
  if (!hypotheses.ok()) return hypotheses.status();
  ViewsDetection best;
  best.score = -std::numeric_limits<double>::infinity();
  for (const Hypothesis& h : *hypotheses) {
    if (stop && stop()) return absl::CancelledError("matching cancelled");
    ViewsDetection d = Refine(c, h);
    if (d.score > best.score) best = d;
  }
  if (!std::isfinite(best.score)) return none;
  best.present = best.score >= options.decision_threshold;
  return best;
}

absl::StatusOr<ViewsClassification> ClassifyViews(std::span<const ViewsModel* const> models,
                                                  const PinholeCamera& camera,
                                                  std::span<const Eigen::Vector2d> points,
                                                  const ViewsMatchOptions& options,
                                                  const StopRequested& stop) {
  ViewsClassification out;
  for (size_t i = 0; i < models.size(); ++i) {
    absl::StatusOr<ViewsDetection> d = MatchViewsModel(*models[i], camera, points, options, stop);
    if (!d.ok()) return d.status();
    out.detections.push_back(*d);
    if (d->present && (out.best < 0 || d->score > out.detections[out.best].score)) {
      out.best = static_cast<int>(i);
    }
  }
  return out;
}

}  // namespace vision
