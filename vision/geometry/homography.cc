#include "vision/geometry/homography.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>

namespace vision {
namespace {

using Matrix3 = Eigen::Matrix3d;

Homography ToArray(const Matrix3& m) {
  const Matrix3 n = m / m(2, 2);
  Homography h;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) h[r * 3 + c] = n(r, c);
  return h;
}

// Squared forward transfer error, or infinity when the point maps behind the camera.
double SquaredError(const Homography& h, const Point2d& m, const Point2d& s) {
  Point2d p;
  if (!Apply(h, m, &p)) return std::numeric_limits<double>::infinity();
  const double dx = p.x - s.x, dy = p.y - s.y;
  return dx * dx + dy * dy;
}

// Similarity taking the points to centroid 0 and mean distance sqrt(2) (Hartley normalisation).
Matrix3 Normaliser(std::span<const Point2d> points, std::span<const int> subset) {
  double cx = 0, cy = 0;
  for (int i : subset) cx += points[i].x, cy += points[i].y;
  cx /= subset.size();
  cy /= subset.size();
  double spread = 0;
  for (int i : subset) spread += std::hypot(points[i].x - cx, points[i].y - cy);
  spread /= subset.size();
  const double s = spread > 1e-12 ? std::sqrt(2.0) / spread : 1.0;
  Matrix3 t;
  t << s, 0, -s * cx, 0, s, -s * cy, 0, 0, 1;
  return t;
}

// Direct linear transform over `subset` (>= 4 correspondences); false if degenerate.
bool FitDlt(std::span<const Point2d> model, std::span<const Point2d> scene, std::span<const int> subset,
            Homography* out, std::span<const double> weights = {}) {
  const Matrix3 tm = Normaliser(model, subset);
  const Matrix3 ts = Normaliser(scene, subset);
  Eigen::Matrix<double, 9, 9> ata = Eigen::Matrix<double, 9, 9>::Zero();
  for (int i : subset) {
    const Eigen::Vector3d m = tm * Eigen::Vector3d(model[i].x, model[i].y, 1);
    const Eigen::Vector3d s = ts * Eigen::Vector3d(scene[i].x, scene[i].y, 1);
    Eigen::Matrix<double, 9, 1> r1, r2;
    r1 << m.x(), m.y(), 1, 0, 0, 0, -s.x() * m.x(), -s.x() * m.y(), -s.x();
    r2 << 0, 0, 0, m.x(), m.y(), 1, -s.y() * m.x(), -s.y() * m.y(), -s.y();
    const double w = weights.empty() ? 1.0 : weights[i] * weights[i];
    ata += w * (r1 * r1.transpose() + r2 * r2.transpose());
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(ata);
  if (eig.info() != Eigen::Success) return false;
  // A unique solution has one (near) zero eigenvalue; a second one means a degenerate configuration.
  const auto& values = eig.eigenvalues();
  if (values(1) < 1e-12 * std::max(1.0, values(8))) return false;
  const Eigen::Matrix<double, 9, 1> v = eig.eigenvectors().col(0);
  Matrix3 hn;
  hn << v(0), v(1), v(2), v(3), v(4), v(5), v(6), v(7), v(8);
  const Matrix3 h = ts.inverse() * hn * tm;
  if (!h.allFinite() || std::abs(h(2, 2)) < 1e-12) return false;
  *out = ToArray(h);
  return true;
}

// Scale of the Cauchy loss in MinimiseTransferError, in robust standard deviations (1.4826 times
// the median) of the starting fit's residuals. Chosen on the bench's tuning split (mean corner
// error 0.235 px at 0.5, 0.241 at 1, 0.253 at 0.25, 0.265 at 2.385, the textbook 95 % efficiency;
// 0.25-1 are within the noise of MSAC's random samples; docs/results.md, "Choosing the loss's
// scale").
constexpr double kTransferLossScale = 0.5;

// Levenberg-Marquardt on a robust transfer error over `subset`: the sum of rho(weight *
// |h(model) - scene|) with the Cauchy loss rho(r) = c^2 log(1 + r^2 / c^2). Least squares on the
// transfer error is the maximum-likelihood fit when scene positions carry Gaussian noise (Hartley
// and Zisserman, section 4.2.5), which the DLT's algebraic error only approximates; but matches
// within the inlier distance are not all right (a neighbouring corner, a repeated pattern), and
// the robust loss keeps them from pulling the fit. Starts from `*h` and works in
// Hartley-normalised coordinates with h33 = 1 (scene normalisation is a similarity, so residual
// ratios are the pixels'). Returns false, leaving `*h`, when no step lowers the cost.
bool MinimiseTransferError(std::span<const Point2d> model, std::span<const Point2d> scene,
                           std::span<const int> subset, std::span<const double> weights,
                           Homography* h) {
  const Matrix3 tm = Normaliser(model, subset);
  const Matrix3 ts = Normaliser(scene, subset);
  Matrix3 start;
  for (int i = 0; i < 9; ++i) start(i / 3, i % 3) = (*h)[i];
  start = ts * start * tm.inverse();
  if (std::abs(start(2, 2)) < 1e-12) return false;
  start /= start(2, 2);
  std::vector<Eigen::Vector2d> m, s;
  std::vector<double> w;
  for (int i : subset) {
    m.push_back((tm * Eigen::Vector3d(model[i].x, model[i].y, 1)).hnormalized());
    s.push_back((ts * Eigen::Vector3d(scene[i].x, scene[i].y, 1)).hnormalized());
    w.push_back(weights.empty() ? 1.0 : weights[i]);
  }
  using Vector8 = Eigen::Matrix<double, 8, 1>;
  using Matrix8 = Eigen::Matrix<double, 8, 8>;
  // Cauchy loss at kTransferLossScale robust standard deviations of the starting fit's residuals.
  std::vector<double> residuals;
  for (size_t k = 0; k < m.size(); ++k) {
    residuals.push_back(w[k] * ((start * m[k].homogeneous()).hnormalized() - s[k]).norm());
  }
  std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
  const double c = kTransferLossScale * 1.4826 * residuals[residuals.size() / 2];
  if (!(c > 0)) return false;  // an exact fit
  const double c2 = c * c;
  // Cost at `p` (h11..h32, h33 = 1), and its Gauss-Newton normal equations when asked.
  const auto cost = [&](const Vector8& p, Matrix8* jtj, Vector8* jtr) {
    if (jtj) jtj->setZero(), jtr->setZero();
    double sum = 0;
    for (size_t k = 0; k < m.size(); ++k) {
      const double x = m[k].x(), y = m[k].y();
      const double d = p(6) * x + p(7) * y + 1;
      if (d <= 1e-12) return std::numeric_limits<double>::infinity();
      const double u = (p(0) * x + p(1) * y + p(2)) / d;
      const double v = (p(3) * x + p(4) * y + p(5)) / d;
      double ru = w[k] * (u - s[k].x()), rv = w[k] * (v - s[k].y());
      const double r2 = ru * ru + rv * rv;
      sum += c2 * std::log1p(r2 / c2);
      if (!jtj) continue;
      // Iteratively reweighted: the Cauchy weight 1 / (1 + r^2 / c^2) on residual and Jacobian.
      const double sw = 1 / std::sqrt(1 + r2 / c2);
      ru *= sw, rv *= sw;
      Vector8 ju, jv;
      ju << x, y, 1, 0, 0, 0, -u * x, -u * y;
      jv << 0, 0, 0, x, y, 1, -v * x, -v * y;
      ju *= sw * w[k] / d;
      jv *= sw * w[k] / d;
      *jtj += ju * ju.transpose() + jv * jv.transpose();
      *jtr += ju * ru + jv * rv;
    }
    return sum;
  };
  Vector8 p;
  p << start(0, 0), start(0, 1), start(0, 2), start(1, 0), start(1, 1), start(1, 2), start(2, 0),
      start(2, 1);
  Matrix8 jtj;
  Vector8 jtr;
  bool improved = false;
  double current = cost(p, &jtj, &jtr);
  if (!std::isfinite(current)) return false;
  double lambda = 1e-3;
  for (int iteration = 0; iteration < 20 && lambda < 1e10; ++iteration) {
    Matrix8 damped = jtj;
    damped.diagonal() *= 1 + lambda;
    const Vector8 step = damped.ldlt().solve(-jtr);
    const Vector8 next = p + step;
    // The trial's normal equations too: most steps are taken, and then they are the next
    // iteration's.
    Matrix8 next_jtj;
    Vector8 next_jtr;
    const double next_cost = cost(next, &next_jtj, &next_jtr);
    if (!(next_cost < current)) {
      lambda *= 10;
      continue;
    }
    const bool converged = current - next_cost <= 1e-12 * current;
    p = next;
    current = next_cost;
    jtj = next_jtj;
    jtr = next_jtr;
    improved = true;
    lambda = std::max(lambda / 10, 1e-9);
    if (converged) break;
  }
  if (!improved) return false;
  Matrix3 hn;
  hn << p(0), p(1), p(2), p(3), p(4), p(5), p(6), p(7), 1;
  const Matrix3 refined = ts.inverse() * hn * tm;
  if (!refined.allFinite() || std::abs(refined(2, 2)) < 1e-12) return false;
  *h = ToArray(refined);
  return true;
}

double SignedArea(const Point2d& a, const Point2d& b, const Point2d& c) {
  return 0.5 * ((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
}

// The indices of the set entries of `mask`.
std::vector<int> InlierIndices(const std::vector<uint8_t>& mask) {
  std::vector<int> indices;
  for (size_t i = 0; i < mask.size(); ++i)
    if (mask[i]) indices.push_back(static_cast<int>(i));
  return indices;
}

int CountInliers(const Homography& h, std::span<const Point2d> model, std::span<const Point2d> scene,
                 double threshold2, std::vector<uint8_t>* mask) {
  int count = 0;
  mask->assign(model.size(), 0);
  for (size_t i = 0; i < model.size(); ++i) {
    if (SquaredError(h, model[i], scene[i]) <= threshold2) {
      (*mask)[i] = 1;
      ++count;
    }
  }
  return count;
}

// Hypothesis search over area-ratio-checked minimal samples, scored by LMedS or MSAC.
bool SampleSearch(std::span<const Point2d> model, std::span<const Point2d> scene,
                  const HomographyOptions& options, Homography* best) {
  const int n = static_cast<int>(model.size());
  const double t2 = options.inlier_threshold_px * options.inlier_threshold_px;
  std::mt19937 rng(options.seed);
  std::vector<double> errors(n);
  double best_cost = std::numeric_limits<double>::infinity();
  bool found = false;
  int needed = options.max_iterations;
  // PROSAC's schedule over T_N = max_iterations: T_pool is how many of T_N uniform samples would
  // fall within the first `pool` correspondences; the pool grows by one when the iteration count
  // reaches t_grow, the running sum of ceil(T_pool+1 - T_pool). A sample takes the pool's newest
  // correspondence and 3 older ones; once the pool is all of them, 4 at random.
  int pool = options.ordered ? std::min(n, 4) : n;
  double t_pool = options.max_iterations;
  for (int i = 0; i < 4; ++i) t_pool *= (4.0 - i) / (n - i);
  double t_grow = 1;
  for (int it = 0; it < needed && it < options.max_iterations; ++it) {
    if (pool < n && it >= t_grow) {
      const double t_next = t_pool * (pool + 1) / (pool + 1 - 4);
      t_grow += std::ceil(t_next - t_pool);
      t_pool = t_next;
      ++pool;
    }
    std::array<int, 4> s;
    const bool growing = pool < n;
    if (growing) s[0] = pool - 1;
    std::uniform_int_distribution<int> pick(0, growing ? pool - 2 : n - 1);
    for (int k = growing ? 1 : 0; k < 4; ++k) {
      do s[k] = pick(rng);
      while (std::find(s.begin(), s.begin() + k, s[k]) != s.begin() + k);
    }
    const std::array<Point2d, 4> ms{model[s[0]], model[s[1]], model[s[2]], model[s[3]]};
    const std::array<Point2d, 4> ss{scene[s[0]], scene[s[1]], scene[s[2]], scene[s[3]]};
    if (!AreaRatioConsistent(ms, ss, options.area_ratio_tolerance)) continue;
    Homography h;
    if (!FitDlt(model, scene, s, &h)) continue;
    double cost = 0;
    int inliers = 0;
    for (int i = 0; i < n; ++i) {
      errors[i] = SquaredError(h, model[i], scene[i]);
      if (errors[i] <= t2) ++inliers;
    }
    if (options.method == HomographyMethod::kLmeds) {
      std::nth_element(errors.begin(), errors.begin() + n / 2, errors.end());
      cost = errors[n / 2];
    } else {
      for (double e : errors) cost += std::min(e, t2);
    }
    if (cost < best_cost) {
      best_cost = cost;
      *best = h;
      found = true;
      if (options.method == HomographyMethod::kRansac && inliers >= 4) {
        // Standard adaptive stopping: enough samples that one was all-inlier with `confidence`.
        const double w4 = std::pow(static_cast<double>(inliers) / n, 4);
        if (w4 >= 1) break;
        // With few inliers among many matches the count exceeds any int: clamp before the cast.
        const double samples = std::ceil(std::log(1 - options.confidence) / std::log1p(-w4));
        needed = static_cast<int>(std::min<double>(samples, options.max_iterations));
      }
    }
  }
  return found;
}

}  // namespace

bool Apply(const Homography& h, const Point2d& p, Point2d* out) {
  const double w = h[6] * p.x + h[7] * p.y + h[8];
  if (!(w > 1e-12)) return false;
  out->x = (h[0] * p.x + h[1] * p.y + h[2]) / w;
  out->y = (h[3] * p.x + h[4] * p.y + h[5]) / w;
  return true;
}

double LocalScale(const Homography& h, const Point2d& p) {
  const double w = h[6] * p.x + h[7] * p.y + h[8];
  const double u = (h[0] * p.x + h[1] * p.y + h[2]) / w;
  const double v = (h[3] * p.x + h[4] * p.y + h[5]) / w;
  const double j00 = (h[0] - u * h[6]) / w, j01 = (h[1] - u * h[7]) / w;
  const double j10 = (h[3] - v * h[6]) / w, j11 = (h[4] - v * h[7]) / w;
  return std::sqrt(std::abs(j00 * j11 - j01 * j10));
}

bool AreaRatioConsistent(const std::array<Point2d, 4>& model, const std::array<Point2d, 4>& scene,
                         double tolerance) {
  static constexpr int kTriangles[4][3] = {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}};
  std::array<double, 4> am, as;
  for (int t = 0; t < 4; ++t) {
    const auto& [a, b, c] = kTriangles[t];
    am[t] = SignedArea(model[a], model[b], model[c]);
    as[t] = SignedArea(scene[a], scene[b], scene[c]);
    // Collinear triples give no homography; opposite signs mean a reflection, which no view gives.
    if (std::abs(am[t]) < 1e-6 || std::abs(as[t]) < 1e-6 || (am[t] > 0) != (as[t] > 0)) return false;
  }
  const double ratio_model = am[1] / am[0];
  const double ratio_scene = as[1] / as[0];
  const double change = ratio_scene / ratio_model;
  return change <= tolerance && change >= 1 / tolerance;
}

absl::StatusOr<HomographyFit> EstimateHomography(std::span<const Point2d> model,
                                                 std::span<const Point2d> scene,
                                                 const HomographyOptions& options) {
  if (model.size() != scene.size() || model.size() < 4) {
    return absl::NotFoundError("a homography needs at least 4 correspondences");
  }
  Homography h;
  if (options.method == HomographyMethod::kMagsac) {
    std::vector<cv::Point2f> m, s;
    for (size_t i = 0; i < model.size(); ++i) {
      m.emplace_back(static_cast<float>(model[i].x), static_cast<float>(model[i].y));
      s.emplace_back(static_cast<float>(scene[i].x), static_cast<float>(scene[i].y));
    }
    cv::Mat found;
    try {
      found = cv::findHomography(m, s, cv::USAC_MAGSAC, options.inlier_threshold_px, cv::noArray(),
                                 options.max_iterations, options.confidence);
    } catch (const cv::Exception&) {
      found.release();
    }
    if (found.empty()) return absl::NotFoundError("no homography fits the correspondences");
    for (int i = 0; i < 9; ++i) h[i] = found.at<double>(i / 3, i % 3) / found.at<double>(2, 2);
  } else if (!SampleSearch(model, scene, options, &h)) {
    return absl::NotFoundError("no non-degenerate sample of 4 correspondences");
  }
  return RefineHomography(model, scene, h, options.inlier_threshold_px);
}

HomographyFit RefineHomography(std::span<const Point2d> model, std::span<const Point2d> scene,
                               const Homography& h, double inlier_threshold_px,
                               std::span<const double> weights) {
  const double t2 = inlier_threshold_px * inlier_threshold_px;
  HomographyFit fit;
  fit.h = h;
  fit.inliers = CountInliers(fit.h, model, scene, t2, &fit.inlier_mask);
  // Takes `refined` unless it would lose inliers.
  const auto take = [&](const Homography& refined) {
    std::vector<uint8_t> mask;
    const int inliers = CountInliers(refined, model, scene, t2, &mask);
    if (inliers < fit.inliers) return false;
    fit.h = refined;
    fit.inliers = inliers;
    fit.inlier_mask = std::move(mask);
    return true;
  };
  for (int round = 0; round < 3 && fit.inliers >= 4; ++round) {
    Homography refined;
    if (!FitDlt(model, scene, InlierIndices(fit.inlier_mask), &refined, weights)) break;
    const int before = fit.inliers;
    if (!take(refined) || fit.inliers == before) break;
  }
  // Then the robust transfer error on the inliers the refits settled on.
  const std::vector<int> inliers = InlierIndices(fit.inlier_mask);
  Homography refined = fit.h;
  if (inliers.size() > 4 && MinimiseTransferError(model, scene, inliers, weights, &refined)) {
    take(refined);
  }
  return fit;
}

bool PlausibleOutline(const Homography& h, int model_width, int model_height, double min_side_px,
                      double max_anisotropy) {
  const std::array<Point2d, 4> corners{Point2d{0, 0}, Point2d{double(model_width), 0},
                                       Point2d{double(model_width), double(model_height)},
                                       Point2d{0, double(model_height)}};
  std::array<Point2d, 4> q;
  for (int i = 0; i < 4; ++i)
    if (!Apply(h, corners[i], &q[i])) return false;
  for (int i = 0; i < 4; ++i) {
    const Point2d& a = q[i];
    const Point2d& b = q[(i + 1) % 4];
    const Point2d& c = q[(i + 2) % 4];
    // Model corners run clockwise on screen (y down): every turn must stay positive.
    if (SignedArea(a, b, c) <= 0) return false;
    if (std::hypot(b.x - a.x, b.y - a.y) < min_side_px) return false;
  }
  // Singular values of the Jacobian at the model centre: how much the map stretches one way more
  // than the other.
  const double x = model_width / 2.0, y = model_height / 2.0;
  const double w = h[6] * x + h[7] * y + h[8];
  const double u = (h[0] * x + h[1] * y + h[2]) / w;
  const double v = (h[3] * x + h[4] * y + h[5]) / w;
  Eigen::Matrix2d j;
  j << (h[0] - u * h[6]) / w, (h[1] - u * h[7]) / w, (h[3] - v * h[6]) / w, (h[4] - v * h[7]) / w;
  const Eigen::Vector2d sv = Eigen::JacobiSVD<Eigen::Matrix2d>(j).singularValues();
  return sv(1) > 1e-9 && sv(0) / sv(1) <= max_anisotropy;
}

Eigen::Matrix3d FourPointHomography(const std::array<Eigen::Vector2d, 4>& from,
                                    const std::array<Eigen::Vector2d, 4>& to) {
  Eigen::Matrix<double, 8, 8> a;
  Eigen::Matrix<double, 8, 1> b;
  for (int i = 0; i < 4; ++i) {
    const double x = from[i].x(), y = from[i].y(), u = to[i].x(), v = to[i].y();
    a.row(2 * i) << x, y, 1, 0, 0, 0, -u * x, -u * y;
    a.row(2 * i + 1) << 0, 0, 0, x, y, 1, -v * x, -v * y;
    b(2 * i) = u;
    b(2 * i + 1) = v;
  }
  const Eigen::Matrix<double, 8, 1> h = a.fullPivLu().solve(b);
  Eigen::Matrix3d m;
  m << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), 1;
  return m;
}

}  // namespace vision
