// Learning Denzler et al.'s statistical 3D object model (IROS 1994, eq. 5-9) from 2D views with
// known poses and no correspondences between them: ray-intersection voting proposes the features
// and their number, EM estimates means, covariances and weights. docs/architecture.md has the
// measurements behind the choices.
#ifndef RECOGNITION_VISION_VIEWS_EM_LEARNING_H_
#define RECOGNITION_VISION_VIEWS_EM_LEARNING_H_

#include <Eigen/Core>
#include <optional>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"
#include "vision/stop.h"
#include "vision/views/views_model.h"

namespace vision {

// Two views triangulate a candidate feature and a third confirms it against clutter.
inline constexpr int kMinLearningViews = 3;

// One training view: where the camera was and the point features detected in its image
// (point_features.h), in no particular order and including background points.
struct PosedPoints {
  SE3 camera_from_object;
  std::optional<PinholeCamera> camera;  // the view's intrinsics; required
  std::vector<Eigen::Vector2d> points;  // pixels
};

struct EmOptions {
  double pixel_sigma = 1;  // detector noise, pixels: the sigma^2 I added to every projection
  // Initialisation. A 3D point is a candidate when two rays of views between min and max pair
  // angle apart meet within `vote_radius_sigmas` pixel sigmas in both images; its support is the
  // number of views with an unclaimed point that close to its projection. Candidates become
  // features greedily by support (each claims the points it explains) while the support is at least
  // max(kMinLearningViews, min_support_fraction * views): this rule fixes K, capped at
  // max_features.
  double vote_radius_sigmas = 3;
  double min_support_fraction = 0.3;
  int max_features = 100;
  int pairs_per_view = 3;
  double min_pair_angle_deg = 10;
  double max_pair_angle_deg = 75;
  // EM stops after max_iterations or when the log-likelihood gains less than `tolerance` times
  // its magnitude. Features that explain fewer observations than the support rule asks are pruned
  // and EM runs again.
  int max_iterations = 100;
  double tolerance = 1e-8;
  // Floor of every covariance eigenvalue, as a fraction of the object size (keeps them positive
  // definite when the pixel noise alone explains the observations).
  double min_sigma_fraction = 1e-4;
};

// The model of the object seen in `views`. INVALID_ARGUMENT naming the view and the problem when
// there are fewer than kMinLearningViews views, a view has no intrinsics, a rotation that is not
// one
// (|R^T R - I| > 1e-6 or det < 0), a non-finite translation or point, or no points; or options out
// of range; or when no 3D point is seen consistently in enough views to make a feature. CANCELLED
// if `stop` asks (polled per initialisation view and per EM iteration).
absl::StatusOr<ViewsModel> LearnViewsModel(std::span<const PosedPoints> views,
                                           const EmOptions& options = {},
                                           const StopRequested& stop = {});

}  // namespace vision

#endif  // RECOGNITION_VISION_VIEWS_EM_LEARNING_H_
