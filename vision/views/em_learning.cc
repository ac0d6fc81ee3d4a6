#include "vision/views/em_learning.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <queue>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace vision {
namespace {

using Matrix23d = Eigen::Matrix<double, 2, 3>;

constexpr double kRotationTolerance = 1e-6;
constexpr double kMinDepth = 1e-9;  // camera-frame z below which a point does not project

// A view prepared for learning.
struct View {
  const PosedPoints* in = nullptr;
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  Eigen::Vector3d centre;             // camera centre, object frame
  Eigen::Vector3d axis;               // optical axis, object frame
  std::vector<Eigen::Vector3d> rays;  // unit, object frame, one per point
  double log_background = 0;          // log of the uniform density 1 / image area
};

absl::Status Invalid(size_t view, std::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat("view ", view, ": ", std::string(what)));
}

absl::StatusOr<std::vector<View>> Prepare(std::span<const PosedPoints> views) {
  if (views.size() < static_cast<size_t>(kMinLearningViews)) {
    return absl::InvalidArgumentError(
        absl::StrCat("learning needs at least ", kMinLearningViews, " views, got ", views.size()));
  }
  std::vector<View> out(views.size());
  for (size_t j = 0; j < views.size(); ++j) {
    const PosedPoints& in = views[j];
    if (!in.camera.has_value()) return Invalid(j, "missing intrinsics");
    const Eigen::Matrix3d& r = in.camera_from_object.rotation();
    const Eigen::Vector3d& t = in.camera_from_object.translation();
    if (!r.allFinite() || !t.allFinite()) return Invalid(j, "non-finite pose");
    const double orthogonality = (r.transpose() * r - Eigen::Matrix3d::Identity()).norm();
    if (orthogonality > kRotationTolerance || r.determinant() < 0) {
      return Invalid(j, absl::StrCat("camera_from_object is not a rotation (|R^T R - I| = ",
                                     orthogonality, ", det = ", r.determinant(), ")"));
    }
    if (in.points.empty()) return Invalid(j, "no point features");
    View& v = out[j];
    v.in = &in;
    v.rotation = r;
    v.translation = t;
    v.centre = -r.transpose() * t;
    v.axis = r.row(2).transpose();
    v.log_background = -std::log(static_cast<double>(in.camera->width()) * in.camera->height());
    v.rays.reserve(in.points.size());
    for (const Eigen::Vector2d& p : in.points) {
      if (!p.allFinite()) return Invalid(j, "non-finite point");
      const Eigen::Vector2d n = in.camera->Unproject(p);
      v.rays.push_back((r.transpose() * Eigen::Vector3d(n.x(), n.y(), 1)).normalized());
    }
  }
  return out;
}

absl::Status CheckOptions(const EmOptions& o) {
  const bool ok = o.pixel_sigma > 0 && std::isfinite(o.pixel_sigma) && o.vote_radius_sigmas > 0 &&
                  o.min_support_fraction >= 0 && o.min_support_fraction <= 1 &&
                  o.max_features >= 1 && o.pairs_per_view >= 1 && o.min_pair_angle_deg >= 0 &&
                  o.max_pair_angle_deg > o.min_pair_angle_deg && o.max_iterations >= 1 &&
                  o.tolerance >= 0 && o.min_sigma_fraction > 0;
  return ok ? absl::OkStatus() : absl::InvalidArgumentError("EM options out of range");
}

// Pixel of object point `x` in view `v`, false when behind the camera.
bool ProjectInto(const View& v, const Eigen::Vector3d& x, Eigen::Vector2d* pixel) {
  const Eigen::Vector3d c = v.rotation * x + v.translation;
  if (c.z() <= kMinDepth) return false;
  *pixel = v.in->camera->Project(c);
  return true;
}

// The point nearest in the least-squares sense to every ray (origin, unit direction).
std::optional<Eigen::Vector3d> IntersectRays(std::span<const Eigen::Vector3d> origins,
                                             std::span<const Eigen::Vector3d> directions) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < origins.size(); ++i) {
    const Eigen::Matrix3d p =
        Eigen::Matrix3d::Identity() - directions[i] * directions[i].transpose();
    a += p;
    b += p * origins[i];
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(a);
  lu.setThreshold(1e-6);
  if (lu.rank() < 3) return std::nullopt;
  return lu.solve(b);
}

struct Voting {
  const std::vector<View>& views;
  double radius_px;
  std::vector<std::vector<bool>> claimed;  // [view][point]

  // Per view, the nearest unclaimed point within the radius of x's projection, or -1.
  std::vector<int> Nearest(const Eigen::Vector3d& x) const {
    std::vector<int> out(views.size(), -1);
    const double r2 = radius_px * radius_px;
    for (size_t j = 0; j < views.size(); ++j) {
      Eigen::Vector2d p;
      if (!ProjectInto(views[j], x, &p)) continue;
      double best = r2;
      const std::vector<Eigen::Vector2d>& points = views[j].in->points;
      for (size_t k = 0; k < points.size(); ++k) {
        const double d2 = (points[k] - p).squaredNorm();
        if (d2 <= best && !claimed[j][k]) best = d2, out[j] = static_cast<int>(k);
      }
    }
    return out;
  }
  static int Support(const std::vector<int>& nearest) {
    return static_cast<int>(
        std::count_if(nearest.begin(), nearest.end(), [](int k) { return k >= 0; }));
  }
};

// Candidate 3D points from pairs of views a moderate angle apart.
absl::StatusOr<std::vector<Eigen::Vector3d>> Candidates(const std::vector<View>& views,
                                                        const EmOptions& o, double radius_px,
                                                        const StopRequested& stop) {
  const double cos_min = std::cos(o.min_pair_angle_deg * std::numbers::pi / 180);
  const double cos_max = std::cos(o.max_pair_angle_deg * std::numbers::pi / 180);
  std::vector<Eigen::Vector3d> out;
  for (size_t j = 0; j < views.size(); ++j) {
    if (stop && stop()) return absl::CancelledError("learning cancelled");
    // The nearest views beyond the minimum angle: the widest baseline with the least change in
    // what is visible.
    std::vector<std::pair<double, size_t>> partners;
    for (size_t l = 0; l < views.size(); ++l) {
      const double c = views[j].axis.dot(views[l].axis);
      if (l != j && c <= cos_min && c >= cos_max) partners.emplace_back(-c, l);
    }
    std::sort(partners.begin(), partners.end());
    if (partners.size() > static_cast<size_t>(o.pairs_per_view)) partners.resize(o.pairs_per_view);
    const View& a = views[j];
    for (const auto& [unused, l] : partners) {
      const View& b = views[l];
      for (const Eigen::Vector3d& ra : a.rays) {
        for (const Eigen::Vector3d& rb : b.rays) {
          const std::array<Eigen::Vector3d, 2> origins = {a.centre, b.centre};
          const std::array<Eigen::Vector3d, 2> dirs = {ra, rb};
          const std::optional<Eigen::Vector3d> x = IntersectRays(origins, dirs);
          if (!x.has_value()) continue;
          Eigen::Vector2d pa, pb;
          if (!ProjectInto(a, *x, &pa) || !ProjectInto(b, *x, &pb)) continue;
          const size_t ia = &ra - a.rays.data(), ib = &rb - b.rays.data();
          if ((pa - a.in->points[ia]).norm() <= radius_px &&
              (pb - b.in->points[ib]).norm() <= radius_px) {
            out.push_back(*x);
          }
        }
      }
    }
  }
  return out;
}

// Greedy set cover of the observations by candidates, strongest support first.
absl::StatusOr<std::vector<Eigen::Vector3d>> Initialise(const std::vector<View>& views,
                                                        const EmOptions& o, int min_support,
                                                        const StopRequested& stop) {
  const double radius_px = o.vote_radius_sigmas * o.pixel_sigma;
  absl::StatusOr<std::vector<Eigen::Vector3d>> candidates = Candidates(views, o, radius_px, stop);
  if (!candidates.ok()) return candidates.status();
  Voting voting{views, radius_px, {}};
  for (const View& v : views) voting.claimed.emplace_back(v.in->points.size(), false);
  // Lazy greedy: a support only falls as points are claimed, so a popped candidate whose support
  // is still current is the best one left.
  std::priority_queue<std::pair<int, size_t>> queue;
  for (size_t c = 0; c < candidates->size(); ++c) {
    const int s = Voting::Support(voting.Nearest((*candidates)[c]));
    if (s >= min_support) queue.emplace(s, c);
  }
  std::vector<Eigen::Vector3d> features;
  size_t pops = 0;
  while (!queue.empty() && features.size() < static_cast<size_t>(o.max_features)) {
    if (++pops % 256 == 0 && stop && stop()) return absl::CancelledError("learning cancelled");
    const auto [support, c] = queue.top();
    queue.pop();
    std::vector<int> nearest = voting.Nearest((*candidates)[c]);
    const int now = Voting::Support(nearest);
    if (now < min_support) continue;
    if (now < support) {
      queue.emplace(now, c);
      continue;
    }
    // Re-triangulate from every supporting ray, then claim what the refined point explains.
    std::vector<Eigen::Vector3d> origins, dirs;
    for (size_t j = 0; j < views.size(); ++j) {
      if (nearest[j] < 0) continue;
      origins.push_back(views[j].centre);
      dirs.push_back(views[j].rays[nearest[j]]);
    }
    Eigen::Vector3d x = (*candidates)[c];
    if (std::optional<Eigen::Vector3d> refined = IntersectRays(origins, dirs)) {
      const std::vector<int> again = voting.Nearest(*refined);
      if (Voting::Support(again) >= now) x = *refined, nearest = again;
    }
    for (size_t j = 0; j < views.size(); ++j)
      if (nearest[j] >= 0) voting.claimed[j][nearest[j]] = true;
    features.push_back(x);
  }
  return features;
}

double Diameter(const std::vector<ViewsFeature>& features) {
  double d = 0;
  for (size_t a = 0; a < features.size(); ++a)
    for (size_t b = a + 1; b < features.size(); ++b)
      d = std::max(d, (features[a].mean - features[b].mean).norm());
  return d;
}

// The projection of one feature in one view, linearised at its mean.
struct Projected {
  bool visible = false;
  Eigen::Vector2d mean;
  Matrix23d jacobian;  // d pixel / d object-frame point
  Eigen::Matrix2d information;
  double log_norm = 0;  // -log(2 pi sqrt(det S))
};

Projected ProjectFeature(const View& v, const ViewsFeature& f, double sigma2) {
  Projected p;
  const Eigen::Vector3d c = v.rotation * f.mean + v.translation;
  if (c.z() <= kMinDepth) return p;
  p.visible = true;
  p.mean = v.in->camera->Project(c);
  p.jacobian = v.in->camera->ProjectJacobian(c) * v.rotation;
  const Eigen::Matrix2d s =
      p.jacobian * f.covariance * p.jacobian.transpose() + sigma2 * Eigen::Matrix2d::Identity();
  p.information = s.inverse();
  p.log_norm = -std::log(2 * std::numbers::pi) - 0.5 * std::log(s.determinant());
  return p;
}

// EM over means, covariances and weights (eq. 7-9); returns the final log-likelihood.
absl::StatusOr<double> RunEm(const std::vector<View>& views, const EmOptions& o, double floor2,
                             ViewsModel& model, const StopRequested& stop) {
  const double sigma2 = o.pixel_sigma * o.pixel_sigma;
  const size_t n = model.features.size();
  size_t total_points = 0;
  for (const View& v : views) total_points += v.in->points.size();
  double previous = -std::numeric_limits<double>::infinity();
  std::vector<Projected> proj(n);
  std::vector<double> logp(n + 1);
  for (int iteration = 0; iteration < o.max_iterations; ++iteration) {
    if (stop && stop()) return absl::CancelledError("learning cancelled");
    // Sufficient statistics of the M-step, accumulated view by view.
    std::vector<double> count(n, 0);
    double background = 0;
    std::vector<Eigen::Matrix3d> hessian(n, Eigen::Matrix3d::Zero());
    std::vector<Eigen::Vector3d> gradient(n, Eigen::Vector3d::Zero());
    std::vector<Eigen::Matrix3d> scatter(n, Eigen::Matrix3d::Zero());
    std::vector<Eigen::Vector3d> posterior_sum(n, Eigen::Vector3d::Zero());
    double log_likelihood = 0;
    for (const View& v : views) {
      for (size_t i = 0; i < n; ++i) proj[i] = ProjectFeature(v, model.features[i], sigma2);
      for (const Eigen::Vector2d& u : v.in->points) {
        // E-step (eq. 6): responsibility of every feature and of the background for u.
        logp[n] = std::log(model.background_weight) + v.log_background;
        double best = logp[n];
        for (size_t i = 0; i < n; ++i) {
          if (!proj[i].visible || model.features[i].weight <= 0) {
            logp[i] = -std::numeric_limits<double>::infinity();
            continue;
          }
          const Eigen::Vector2d d = u - proj[i].mean;
          logp[i] = std::log(model.features[i].weight) + proj[i].log_norm -
                    0.5 * d.dot(proj[i].information * d);
          best = std::max(best, logp[i]);
        }
        double sum = 0;
        for (double l : logp) sum += std::exp(l - best);
        const double log_sum = best + std::log(sum);
        log_likelihood += log_sum;
        background += std::exp(logp[n] - log_sum);
        for (size_t i = 0; i < n; ++i) {
          const double r = std::exp(logp[i] - log_sum);
          if (r < 1e-12) continue;
          const Projected& p = proj[i];
          const ViewsFeature& f = model.features[i];
          const Eigen::Vector2d d = u - p.mean;
          const Eigen::Matrix<double, 3, 2> jt_info = p.jacobian.transpose() * p.information;
          count[i] += r;
          hessian[i] += r * jt_info * p.jacobian;
          gradient[i] += r * jt_info * d;
          // The latent 3D point's posterior given u (linear-Gaussian): mean mu + G d, covariance
          // K - G J K with gain G = K J^T S^-1; its moments give the covariance update (eq. 9).
          const Eigen::Matrix<double, 3, 2> gain = f.covariance * jt_info;
          const Eigen::Vector3d x = f.mean + gain * d;
          scatter[i] += r * (f.covariance - gain * p.jacobian * f.covariance + x * x.transpose());
          posterior_sum[i] += r * x;
        }
      }
    }
    // M-step. Weights (eq. 7).
    for (size_t i = 0; i < n; ++i) model.features[i].weight = count[i] / total_points;
    model.background_weight = background / total_points;
    for (size_t i = 0; i < n; ++i) {
      ViewsFeature& f = model.features[i];
      if (count[i] < 1e-9) continue;
      // Means: a Gauss-Newton step on the responsibility-weighted reprojection error in the
      // metric of each projected covariance, the perspective form of eq. 8's closed form.
      // One step per iteration (a generalised EM): the next E-step relinearises.
      f.mean += hessian[i].ldlt().solve(gradient[i]);
      // Covariances (eq. 9 through the latent point's posterior moments), floored.
      Eigen::Matrix3d k =
          scatter[i] / count[i] - f.mean * (posterior_sum[i] / count[i]).transpose() -
          (posterior_sum[i] / count[i]) * f.mean.transpose() + f.mean * f.mean.transpose();
      k = 0.5 * (k + k.transpose());
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(k);
      const Eigen::Vector3d values = eigen.eigenvalues().cwiseMax(floor2);
      f.covariance = eigen.eigenvectors() * values.asDiagonal() * eigen.eigenvectors().transpose();
    }
    if (std::abs(log_likelihood - previous) <= o.tolerance * std::abs(log_likelihood)) {
      return log_likelihood;
    }
    previous = log_likelihood;
  }
  return previous;
}

}  // namespace

absl::StatusOr<ViewsModel> LearnViewsModel(std::span<const PosedPoints> views,
                                           const EmOptions& options, const StopRequested& stop) {
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  absl::StatusOr<std::vector<View>> prepared = Prepare(views);
  if (!prepared.ok()) return prepared.status();
  const int min_support =
      std::max(kMinLearningViews, static_cast<int>(std::ceil(options.min_support_fraction *
                                                             static_cast<double>(views.size()))));
  absl::StatusOr<std::vector<Eigen::Vector3d>> means =
      Initialise(*prepared, options, min_support, stop);
  if (!means.ok()) return means.status();
  if (means->empty()) {
    return absl::InvalidArgumentError(absl::StrCat("no 3D point is seen consistently in ",
                                                   min_support, " of the ", views.size(),
                                                   " views (are the poses right?)"));
  }
  ViewsModel model;
  model.pixel_sigma = options.pixel_sigma;
  model.training_views = static_cast<int>(views.size());
  size_t total_points = 0;
  for (const PosedPoints& v : views) total_points += v.points.size();
  // Start every feature at its triangulated point with the spread of one pixel sigma at the
  // views' mean depth; weights as if each is seen in every view.
  double mean_depth = 0, mean_focal = 0;
  for (const View& v : *prepared) {
    mean_depth += (v.rotation * (*means)[0] + v.translation).z();
    mean_focal += v.in->camera->fx();
  }
  const double spread = options.pixel_sigma * mean_depth / mean_focal;
  const double initial_weight =
      std::min(1.0 / (means->size() + 1), static_cast<double>(views.size()) / total_points);
  for (const Eigen::Vector3d& m : *means) {
    model.features.push_back({m, spread * spread * Eigen::Matrix3d::Identity(), initial_weight});
  }
  model.background_weight = 1 - initial_weight * model.features.size();
  const double size = Diameter(model.features);
  const double floor = options.min_sigma_fraction * std::max(size, spread);
  // EM, then pruning of features left with too little support, until none is pruned.
  for (;;) {
    absl::StatusOr<double> ll = RunEm(*prepared, options, floor * floor, model, stop);
    if (!ll.ok()) return ll.status();
    const double min_weight = static_cast<double>(min_support) / total_points;
    const size_t before = model.features.size();
    std::erase_if(model.features, [&](const ViewsFeature& f) { return f.weight < min_weight; });
    if (model.features.size() == before) break;
    if (model.features.empty()) {
      return absl::InvalidArgumentError("no feature keeps enough support after EM");
    }
    double sum = model.background_weight;
    for (const ViewsFeature& f : model.features) sum += f.weight;
    model.background_weight += 1 - sum;
  }
  model.size = std::max(Diameter(model.features), floor);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double weight = 0;
  for (const ViewsFeature& f : model.features) centroid += f.weight * f.mean, weight += f.weight;
  centroid /= weight;
  model.min_depth = std::numeric_limits<double>::infinity();
  model.max_depth = 0;
  for (const View& v : *prepared) {
    const double z = (v.rotation * centroid + v.translation).z();
    model.min_depth = std::min(model.min_depth, z);
    model.max_depth = std::max(model.max_depth, z);
  }
  if (!(model.min_depth > 0)) {
    return absl::InvalidArgumentError("the object's centroid is behind a training camera");
  }
  // Weights re-summed exactly so the encoding's check holds after rounding.
  double sum = 0;
  for (const ViewsFeature& f : model.features) sum += f.weight;
  model.background_weight = std::clamp(1 - sum, 0.0, 1.0);
  return model;
}

}  // namespace vision
