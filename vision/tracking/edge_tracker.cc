#include "vision/tracking/edge_tracker.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "vision/tracking/model_view.h"
#include "vision/tracking/surface_appearance.h"

namespace vision {

using namespace tracking_internal;  // NOLINT(build/namespaces): the tracker is built on the model view

namespace {

constexpr int kMaxSearchRange = 64;
constexpr int kMaxLevels = 4;
// Fewer matches than this leave the 6-dof update too weakly determined to attempt.
constexpr int kMinMatches = 8;
// The robust scale never goes below this (level pixels): sub-pixel residuals of a converged pose
// would otherwise shrink Tukey's window until good matches drop out.
constexpr double kMinScalePx = 0.5;
// Bisection steps that place a visibility change along an edge (1/1024 of the sampling step).
constexpr int kBisections = 10;
// Step (pixels) at which VisibleEdges samples the visibility of an edge before bisecting.
constexpr double kVisibilityStepPx = 2;

// An edge can show when a face it borders looks at the camera (a free line always can).
bool Candidate(const View& view, const Edge& e) {
  if (e.faces.empty()) return true;
  for (int f : e.faces) {
    if (view.front[f]) return true;
  }
  return false;
}

// An edge cut to z >= near and to an image rectangle: the image parameter u in [u0, u1] runs
// along the straight pinhole projection q0 -> q1 of the near-clipped 3-D segment p0 -> p1.
struct Span {
  Eigen::Vector3d p0, p1;  // camera frame
  Eigen::Vector2d q0, q1;  // pinhole pixels
  double t0 = 0, t1 = 1;   // p0, p1 as parameters along the model edge a -> b
  double u0 = 0, u1 = 1;

  double Length() const { return (q1 - q0).norm() * (u1 - u0); }
  // The model-edge parameter at image parameter u: 1/z is linear in the image, not z.
  double EdgeParameter(double u) const {
    const double w = u * p0.z() / ((1 - u) * p1.z() + u * p0.z());
    return t0 + w * (t1 - t0);
  }
};

bool ClipEdge(const View& view, const Edge& e, double near, double x0, double y0, double x1,
              double y1, Span* span) {
  const Eigen::Vector3d a = view.pose * view.model->points[e.a];
  const Eigen::Vector3d b = view.pose * view.model->points[e.b];
  double t0 = 0, t1 = 1;
  if (a.z() < near && b.z() < near) return false;
  if (a.z() < near) t0 = (near - a.z()) / (b.z() - a.z());
  if (b.z() < near) t1 = (near - a.z()) / (b.z() - a.z());
  span->t0 = t0;
  span->t1 = t1;
  span->p0 = a + t0 * (b - a);
  span->p1 = a + t1 * (b - a);
  span->q0 = Pinhole(*view.camera, span->p0);
  span->q1 = Pinhole(*view.camera, span->p1);
  // Liang-Barsky.
  const Eigen::Vector2d d = span->q1 - span->q0;
  double u0 = 0, u1 = 1;
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {span->q0.x() - x0, x1 - span->q0.x(), span->q0.y() - y0, y1 - span->q0.y()};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
    } else if (p[i] < 0) {
      u0 = std::max(u0, q[i] / p[i]);
    } else {
      u1 = std::min(u1, q[i] / p[i]);
    }
  }
  if (!(u0 < u1)) return false;
  span->u0 = u0;
  span->u1 = u1;
  return true;
}

Eigen::Vector3d EdgePoint(const View& view, const Edge& e, double t) {
  const Eigen::Vector3d& a = view.model->points[e.a];
  return a + t * (view.model->points[e.b] - a);
}

bool VisibleAt(const View& view, const Edge& e, const Span& span, double u) {
  const Eigen::Vector3d x = EdgePoint(view, e, span.EdgeParameter(u));
  return !Hidden(view, x, Pinhole(*view.camera, view.pose * x), e.faces);
}

void AppendVisibleSegments(const View& view, double near, std::vector<ImageSegment>* out) {
  const PinholeCamera& camera = *view.camera;
  for (const Edge& e : view.geometry->edges) {
    if (!Candidate(view, e)) continue;
    Span span;
    if (!ClipEdge(view, e, near, 0, 0, camera.width() - 1, camera.height() - 1, &span)) continue;
    const int steps = std::max(2, static_cast<int>(std::ceil(span.Length() / kVisibilityStepPx)));
    const double du = (span.u1 - span.u0) / steps;
    auto emit = [&](double ua, double ub) {
      const Eigen::Vector2d pa =
          camera.Project(view.pose * EdgePoint(view, e, span.EdgeParameter(ua)));
      const Eigen::Vector2d pb =
          camera.Project(view.pose * EdgePoint(view, e, span.EdgeParameter(ub)));
      out->push_back({pa, pb});
    };
    // A visibility change between two samples is placed by bisection.
    auto boundary = [&](double lo, double hi, bool lo_visible) {
      for (int i = 0; i < kBisections; ++i) {
        const double mid = 0.5 * (lo + hi);
        (VisibleAt(view, e, span, mid) == lo_visible ? lo : hi) = mid;
      }
      return 0.5 * (lo + hi);
    };
    bool visible = VisibleAt(view, e, span, span.u0);
    double start = span.u0;
    for (int i = 1; i <= steps; ++i) {
      const double u = i == steps ? span.u1 : span.u0 + i * du;
      const bool now = VisibleAt(view, e, span, u);
      if (now == visible) continue;
      const double change = boundary(u - du, u, visible);
      if (visible) emit(start, change);
      start = change;
      visible = now;
    }
    if (visible) emit(start, span.u1);
  }
}

// ---- Image search.

// How many whole steps along `d` from `p` stay inside [0, w - 1) x [0, h - 1), at most `limit`.
int Reach(const Eigen::Vector2d& p, const Eigen::Vector2d& d, int w, int h, int limit) {
  const double hi_x = w - 1.001, hi_y = h - 1.001;
  if (p.x() < 0 || p.y() < 0 || p.x() > hi_x || p.y() > hi_y) return -1;
  double k = limit;
  if (d.x() > 0) k = std::min(k, (hi_x - p.x()) / d.x());
  if (d.x() < 0) k = std::min(k, -p.x() / d.x());
  if (d.y() > 0) k = std::min(k, (hi_y - p.y()) / d.y());
  if (d.y() < 0) k = std::min(k, -p.y() / d.y());
  return static_cast<int>(std::floor(k));
}

struct EdgeHit {
  double offset = 0;  // along the normal, pixels, sub-pixel
  int sign = 0;       // of the intensity step along the normal
  float strength = 0;
};

constexpr int kMaxHypotheses = 4;

// The image edges along the normal `n` through `p`: the intensity profile is averaged over three
// lines parallel to the normal (one pixel apart along the edge) against noise and texture, then
// differentiated by central differences; the `hypotheses` strongest local maxima of the gradient
// with the expected sign (`polarity`, 0 for either) and at least `min_gradient` go to `hits`,
// strongest first, each refined by a parabola through its neighbours. Returns how many.
// The strongest rather than the nearest, by measurement on the textured teabox sequence: an
// object's own texture puts edges of the same polarity inside a foreshortened face, nearer the
// predicted outline than its silhouette, and the nearest maximum locked onto them within ten
// frames (14.9 px mean corner error against 0.20 px for the strongest). But with either polarity
// allowed twice as many maxima compete, and the strongest is often a printed edge beside the
// outline; for those edges the caller keeps the two strongest, and IRLS fits the one nearer the
// model edge at each iteration (the multiple hypotheses of Vacchetti, Lepetit and Fua, ISMAR 2004).
int SearchEdge(const cv::Mat& img, const Eigen::Vector2d& p, const Eigen::Vector2d& n, int range,
               int polarity, double min_gradient, int hypotheses, EdgeHit* hits) {
  const Eigen::Vector2d tangent(-n.y(), n.x());
  int reach_pos = range + 2, reach_neg = range + 2;
  for (int side = -1; side <= 1; side += 2) {
    const Eigen::Vector2d c = p + side * tangent;
    reach_pos = std::min(reach_pos, Reach(c, n, img.cols, img.rows, range + 2));
    reach_neg = std::min(reach_neg, Reach(c, -n, img.cols, img.rows, range + 2));
  }
  // The gradient at k needs the profile at k +- 1, the parabola the gradient at k +- 1.
  const int k_lo = -(reach_neg - 2), k_hi = reach_pos - 2;
  if (k_lo > 0 || k_hi < 0) return false;
  std::array<float, 2 * kMaxSearchRange + 5> profile;
  std::array<float, 2 * kMaxSearchRange + 5> gradient;
  const int base = kMaxSearchRange + 2;  // index of k = 0
  for (int k = k_lo - 2; k <= k_hi + 2; ++k) {
    const Eigen::Vector2d c = p + k * n;
    float sum = 0;
    for (int j = -1; j <= 1; ++j) {
      sum += Bilinear(img, static_cast<float>(c.x() + j * tangent.x()),
                      static_cast<float>(c.y() + j * tangent.y()));
    }
    profile[base + k] = sum;
  }
  for (int k = k_lo - 1; k <= k_hi + 1; ++k) {
    gradient[base + k] = (profile[base + k + 1] - profile[base + k - 1]) * (1.0f / 6);
  }
  // The `hypotheses` strongest maxima, strongest first (ties: the nearer first).
  int found = 0;
  for (int k = k_lo; k <= k_hi; ++k) {
    const float g = gradient[base + k];
    const int sign = g > 0 ? 1 : -1;
    if (polarity != 0 && sign != polarity) continue;
    const float v = sign * g, before = sign * gradient[base + k - 1],
                after = sign * gradient[base + k + 1];
    if (!(v > 0) || v < min_gradient || v < before || v <= after) continue;
    int at = found;
    while (at > 0 && (v > hits[at - 1].strength || (v == hits[at - 1].strength &&
                                                    std::abs(k) < std::abs(hits[at - 1].offset)))) {
      --at;
    }
    if (at >= hypotheses) continue;
    found = std::min(found + 1, hypotheses);
    for (int j = found - 1; j > at; --j) hits[j] = hits[j - 1];
    hits[at] = EdgeHit{static_cast<double>(k), sign, v};
  }
  for (int i = 0; i < found; ++i) {
    const int k = static_cast<int>(hits[i].offset);
    const double a = hits[i].sign * gradient[base + k - 1], b = hits[i].strength,
                 c = hits[i].sign * gradient[base + k + 1];
    const double curvature = a - 2 * b + c;
    const double delta = curvature < 0 ? std::clamp(0.5 * (a - c) / curvature, -0.5, 0.5) : 0.0;
    hits[i].offset = k + delta;
  }
  return found;
}

double Tukey(double r, double c) {
  if (std::abs(r) >= c) return 0;
  const double x = r / c;
  return (1 - x * x) * (1 - x * x);
}

// ---- The tracker.

struct ControlPoint {
  Eigen::Vector3d x;  // on the model edge, object frame
  int edge = 0;
  Eigen::Vector2d pixel, normal;  // at the pose it was sampled at (level pixels)
  bool matched = false;
  int hypotheses = 0;  // image edges found along the normal, strongest first
  std::array<Eigen::Vector2d, kMaxHypotheses> found;
  std::array<int8_t, kMaxHypotheses> signs;
  int chosen = 0;  // the hypothesis nearest the model edge at the current pose
  double residual = 0, weight = 0;
};

absl::Status CheckOptions(const EdgeTrackerOptions& o) {
  if (!(o.control_point_spacing_px >= 1) || !std::isfinite(o.control_point_spacing_px) ||
      o.search_range_px < 1 || o.search_range_px > kMaxSearchRange || o.pyramid_levels < 1 ||
      o.pyramid_levels > kMaxLevels || o.iterations < 1 || o.refine_search_px < 0 ||
      o.refine_search_px > kMaxSearchRange || o.edge_hypotheses < 1 ||
      o.edge_hypotheses > kMaxHypotheses || !(o.min_gradient >= 0) ||
      !(o.tukey_c > 0) || !(o.min_matched_fraction >= 0) || !(o.near_plane_m > 0) ||
      o.border_px < 0 || !(o.min_surface_agreement >= 0 && o.min_surface_agreement <= 1)) {
    return absl::InvalidArgumentError(
        "edge tracker options out of range: spacing >= 1 px, search range 1..64 px, 1..4 "
        "pyramid levels, >= 1 iteration, refine search 0..64 px, 1..4 edge hypotheses, min "
        "gradient >= 0, Tukey c > 0, near plane > 0, border >= 0, surface agreement in [0, 1]");
  }
  return absl::OkStatus();
}

// The camera of pyramid level `level` (cv::pyrDown halves each side, rounding up, and keeps
// pixel centres: x' = (x + 0.5) / 2 - 0.5).
PinholeCamera LevelCamera(const PinholeCamera& c, int level) {
  double fx = c.fx(), fy = c.fy(), cx = c.cx(), cy = c.cy();
  int w = c.width(), h = c.height();
  for (int i = 0; i < level; ++i) {
    fx /= 2;
    fy /= 2;
    cx = (cx + 0.5) / 2 - 0.5;
    cy = (cy + 0.5) / 2 - 0.5;
    w = (w + 1) / 2;
    h = (h + 1) / 2;
  }
  // Scaling a valid camera keeps it valid.
  return *PinholeCamera::Create(fx, fy, cx, cy, c.distortion(), w, h);
}

// Control points every `spacing` pixels along the visible parts of the candidate edges, at least
// `border` pixels inside the image; their normals follow each edge's a -> b direction turned by
// +90 degrees in the image, so a polarity means the same across frames.
void SampleControlPoints(const View& view, double spacing, double border, double near,
                         std::vector<ControlPoint>* points) {
  const PinholeCamera& camera = *view.camera;
  points->clear();
  const auto& edges = view.geometry->edges;
  for (int ei = 0; ei < static_cast<int>(edges.size()); ++ei) {
    const Edge& e = edges[ei];
    if (!Candidate(view, e)) continue;
    Span span;
    if (!ClipEdge(view, e, near, border, border, camera.width() - 1 - border,
                  camera.height() - 1 - border, &span)) {
      continue;
    }
    const int n = static_cast<int>(std::lround(span.Length() / spacing));
    const Eigen::Vector3d direction =
        view.pose.rotation() * (view.model->points[e.b] - view.model->points[e.a]);
    for (int i = 0; i < n; ++i) {
      const double u = span.u0 + (i + 0.5) * (span.u1 - span.u0) / n;
      const Eigen::Vector3d x = EdgePoint(view, e, span.EdgeParameter(u));
      const Eigen::Vector3d xc = view.pose * x;
      if (Hidden(view, x, Pinhole(camera, xc), e.faces)) continue;
      const Eigen::Vector2d pixel = camera.Project(xc);
      if (pixel.x() < border || pixel.y() < border || pixel.x() > camera.width() - 1 - border ||
          pixel.y() > camera.height() - 1 - border) {
        continue;  // distortion moved it out
      }
      const Eigen::Vector2d along = camera.ProjectJacobian(xc) * direction;
      if (!(along.norm() > 0)) continue;
      ControlPoint cp;
      cp.x = x;
      cp.edge = ei;
      cp.pixel = pixel;
      cp.normal = Eigen::Vector2d(-along.y(), along.x()).normalized();
      points->push_back(cp);
    }
  }
}

// Signed distances of the found edges to the model edge at `pose` and their Tukey weights, the
// scale from the median absolute residual; fills the Gauss-Newton system when `h` is given.
void Residuals(const CadModel& model, const Geometry& g, const PinholeCamera& camera,
               const SE3& pose, double tukey_c, std::vector<ControlPoint>* points,
               std::vector<double>* scratch, Matrix6d* h, Vector6d* rhs) {
  scratch->clear();
  for (ControlPoint& cp : *points) {
    if (!cp.matched) continue;
    const Edge& e = g.edges[cp.edge];
    const Eigen::Vector3d xc = pose * cp.x;
    const Eigen::Matrix<double, 2, 3> jp = camera.ProjectJacobian(xc);
    const Eigen::Vector2d along = jp * (pose.rotation() * (model.points[e.b] - model.points[e.a]));
    const Eigen::Vector2d n = Eigen::Vector2d(-along.y(), along.x()).normalized();
    const Eigen::Vector2d projected = camera.Project(xc);
    cp.chosen = 0;
    cp.residual = n.dot(cp.found[0] - projected);
    for (int i = 1; i < cp.hypotheses; ++i) {
      const double r = n.dot(cp.found[i] - projected);
      if (std::abs(r) < std::abs(cp.residual)) {
        cp.residual = r;
        cp.chosen = i;
      }
    }
    scratch->push_back(std::abs(cp.residual));
  }
  if (scratch->empty()) return;
  const auto mid = scratch->begin() + scratch->size() / 2;
  std::nth_element(scratch->begin(), mid, scratch->end());
  const double scale = std::max(kMinScalePx, 1.4826 * *mid);
  if (h != nullptr) {
    h->setZero();
    rhs->setZero();
  }
  for (ControlPoint& cp : *points) {
    if (!cp.matched) continue;
    cp.weight = Tukey(cp.residual, tukey_c * scale);
    if (h == nullptr || cp.weight == 0) continue;
    const Edge& e = g.edges[cp.edge];
    const Eigen::Vector3d xc = pose * cp.x;
    const Eigen::Matrix<double, 2, 3> jp = camera.ProjectJacobian(xc);
    const Eigen::Vector2d along = jp * (pose.rotation() * (model.points[e.b] - model.points[e.a]));
    const Eigen::Vector2d n = Eigen::Vector2d(-along.y(), along.x()).normalized();
    // d(distance)/d(xi) for T <- exp(xi) T: the point moves by rho + phi x p = [I, -p^] xi.
    Eigen::Matrix<double, 3, 6> dp;
    dp << Eigen::Matrix3d::Identity(), -Hat(xc);
    const Eigen::Matrix<double, 1, 6> j = n.transpose() * jp * dp;
    *h += cp.weight * j.transpose() * j;
    *rhs += cp.weight * j.transpose() * cp.residual;
  }
}

// Solves the normal equations, damped (Levenberg) when they are close to singular, as with a
// single visible face whose depth and tilt trade off.
bool SolveStep(const Matrix6d& h, const Vector6d& rhs, Vector6d* xi) {
  Eigen::LDLT<Matrix6d> ldlt(h);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-10)) {
    const double damping = 1e-4 * h.diagonal().maxCoeff();
    if (!(damping > 0)) return false;
    ldlt.compute(h + damping * Matrix6d::Identity());
    if (ldlt.info() != Eigen::Success) return false;
  }
  *xi = ldlt.solve(rhs);
  return xi->allFinite();
}

}  // namespace

struct EdgeTracker::State {
  Geometry geometry;
  std::vector<PinholeCamera> cameras;       // per pyramid level
  std::array<cv::Mat, kMaxLevels> pyramid;  // level 0 unused: the caller's image
  std::vector<int8_t> polarity;             // per geometry edge: +1, -1, 0 = unknown
  SurfaceAppearance surface;                // recorded on the first frame tracked after Reset
  // Scratch kept across frames so that tracking does not allocate once warm.
  View view;
  std::vector<ControlPoint> points;
  std::vector<double> scratch;
  std::vector<std::array<int, 2>> votes;  // per edge: (sum of signs, count)
};

std::vector<ImageSegment> VisibleEdges(const CadModel& model, const PinholeCamera& camera,
                                       const SE3& pose, double near_plane_m) {
  if (!pose.Matrix().allFinite()) return {};
  const Geometry g = BuildGeometry(model);
  View view;
  BuildView(g, model, camera, pose, &view);
  std::vector<ImageSegment> out;
  AppendVisibleSegments(view, near_plane_m, &out);
  return out;
}

EdgeTracker::EdgeTracker(CadModel model, PinholeCamera camera, EdgeTrackerOptions options)
    : model_(std::move(model)),
      camera_(std::move(camera)),
      options_(options),
      state_(std::make_unique<State>()) {
  state_->geometry = BuildGeometry(model_);
  for (int level = 0; level < kMaxLevels; ++level) {
    state_->cameras.push_back(LevelCamera(camera_, level));
  }
  Reset();
}

EdgeTracker::~EdgeTracker() = default;
EdgeTracker::EdgeTracker(EdgeTracker&&) noexcept = default;
EdgeTracker& EdgeTracker::operator=(EdgeTracker&&) noexcept = default;

void EdgeTracker::Reset() {
  state_->polarity.assign(state_->geometry.edges.size(), 0);
  state_->surface.Clear();
}

absl::StatusOr<int> EdgeTracker::SearchAndFit(const cv::Mat& img, int level, int range,
                                              const StopRequested& stop, SE3& pose) {
  if (stop && stop()) return absl::CancelledError("edge tracking stopped");
  State& st = *state_;
  const EdgeTrackerOptions& o = options_;
  const PinholeCamera& camera = st.cameras[level];
  BuildView(st.geometry, model_, camera, pose, &st.view);
  SampleControlPoints(st.view, o.control_point_spacing_px, o.border_px, o.near_plane_m,
                      &st.points);
  int matched = 0;
  for (ControlPoint& cp : st.points) {
    std::array<EdgeHit, kMaxHypotheses> hits;
    const int polarity = st.polarity[cp.edge];
    cp.hypotheses = SearchEdge(img, cp.pixel, cp.normal, range, polarity, o.min_gradient,
                               polarity == 0 ? o.edge_hypotheses : 1, hits.data());
    cp.matched = cp.hypotheses > 0;
    if (!cp.matched) continue;
    for (int i = 0; i < cp.hypotheses; ++i) {
      cp.found[i] = cp.pixel + hits[i].offset * cp.normal;
      cp.signs[i] = static_cast<int8_t>(hits[i].sign);
    }
    ++matched;
  }
  if (matched < kMinMatches) return matched;
  for (int it = 0; it < o.iterations; ++it) {
    if (stop && stop()) return absl::CancelledError("edge tracking stopped");
    Matrix6d h;
    Vector6d rhs, xi;
    Residuals(model_, st.geometry, camera, pose, o.tukey_c, &st.points, &st.scratch, &h, &rhs);
    if (!SolveStep(h, rhs, &xi)) break;
    pose = SE3::Exp(xi) * pose;
    // Converged: 1e-6 m or rad moves a point well under 0.01 px at the working distances.
    if (xi.squaredNorm() < 1e-12) break;
  }
  return matched;
}

absl::StatusOr<EdgeTrackResult> EdgeTracker::Track(const cv::Mat& gray, const SE3& predicted,
                                                   const StopRequested& stop, int extra_levels) {
  if (gray.type() != CV_8UC1 || gray.cols != camera_.width() || gray.rows != camera_.height()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the edge tracker needs an 8-bit gray image of ", camera_.width(), "x", camera_.height(),
        ", got type ", gray.type(), " of ", gray.cols, "x", gray.rows));
  }
  if (absl::Status s = CheckOptions(options_); !s.ok()) return s;
  if (extra_levels < 0) {
    return absl::InvalidArgumentError(absl::StrCat("extra pyramid levels must be >= 0, got ",
                                                   extra_levels));
  }
  if (!predicted.Matrix().allFinite()) {
    return absl::InvalidArgumentError("the predicted pose is not finite");
  }
  State& st = *state_;
  const EdgeTrackerOptions& o = options_;
  const int levels = std::min(kMaxLevels, o.pyramid_levels + std::min(extra_levels, kMaxLevels));
  for (int level = 1; level < levels; ++level) {
    cv::pyrDown(level == 1 ? gray : st.pyramid[level - 1], st.pyramid[level]);
  }

  SE3 pose = predicted;
  EdgeTrackResult result;
  for (int level = levels - 1; level >= 0; --level) {
    absl::StatusOr<int> matched =
        SearchAndFit(level == 0 ? gray : st.pyramid[level], level, o.search_range_px, stop, pose);
    if (!matched.ok()) return matched.status();
    if (level == 0) {
      result.control_points = static_cast<int>(st.points.size());
      result.matched = *matched;
      result.matched_fraction =
          st.points.empty() ? 0.0 : static_cast<double>(*matched) / st.points.size();
    }
  }
  if (o.refine_search_px > 0 && result.matched >= kMinMatches) {
    absl::StatusOr<int> refined = SearchAndFit(gray, 0, o.refine_search_px, stop, pose);
    if (!refined.ok()) return refined.status();
  }

  result.lost = result.matched < kMinMatches || result.matched_fraction < o.min_matched_fraction;
  const SurfaceAppearanceOptions surface_options;
  const bool check_surface = o.min_surface_agreement > 0;
  // The final pose's view serves the surface test, its recording and the contour (a frame lost
  // by its edges needs only the predicted pose's).
  if (!result.lost) {
    BuildView(st.geometry, model_, camera_, pose, &st.view);
    if (check_surface && st.surface.laid_out()) {
      const AppearanceMatch match = st.surface.Compare(st.view, gray, surface_options);
      result.surface_patches = match.compared;
      result.surface_agreement = match.agreement();
      result.lost = match.compared >= kMinSurfacePatches &&
                    match.agreement() < o.min_surface_agreement;
    }
  }
  if (result.lost) {
    result.pose = predicted;
    BuildView(st.geometry, model_, camera_, predicted, &st.view);
  } else {
    result.pose = pose;
    // Residuals and weights at the final pose give the reported fit and the polarity votes.
    Residuals(model_, st.geometry, st.cameras[0], pose, o.tukey_c, &st.points, &st.scratch, nullptr,
              nullptr);
    double sum_w = 0, sum_wr2 = 0;
    st.votes.assign(st.geometry.edges.size(), {0, 0});
    for (const ControlPoint& cp : st.points) {
      if (!cp.matched || cp.weight == 0) continue;
      sum_w += cp.weight;
      sum_wr2 += cp.weight * cp.residual * cp.residual;
      st.votes[cp.edge][0] += cp.signs[cp.chosen];
      st.votes[cp.edge][1] += 1;
    }
    result.residual_px = sum_w > 0 ? std::sqrt(sum_wr2 / sum_w) : 0;
    // An edge keeps a polarity only when its inliers agree clearly (a silhouette over a varied
    // background may have both).
    for (size_t e = 0; e < st.votes.size(); ++e) {
      const auto [sum, count] = st.votes[e];
      st.polarity[e] = count >= 2 && std::abs(sum) >= 0.8 * count ? (sum > 0 ? 1 : -1) : 0;
    }
    if (check_surface) {
      if (st.surface.laid_out()) {
        st.surface.RecordNew(st.view, gray, surface_options);
      } else {
        st.surface.Record(st.view, gray, surface_options);
      }
    }
  }
  AppendVisibleSegments(st.view, o.near_plane_m, &result.visible_edges);
  return result;
}

absl::StatusOr<std::optional<SE3>> AlignToEdges(const CadModel& model, const PinholeCamera& camera,
                                                const cv::Mat& gray, const SE3& pose,
                                                const StopRequested& stop) {
  EdgeTracker tracker(model, camera);
  absl::StatusOr<EdgeTrackResult> tracked = tracker.Track(gray, pose, stop);
  if (!tracked.ok()) return tracked.status();
  if (tracked->lost) return std::nullopt;
  return tracked->pose;
}

}  // namespace vision
