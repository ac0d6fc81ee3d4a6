// Classification and 6D pose with Denzler et al.'s views models (IROS 1994, eq. 10): the pose that
// maximises the likelihood of a new image's points under the model's projected mixture, found by a
// global search (rotation grid x depth levels, image translation by Hough voting) and refined by
// EM over the pose with deterministic annealing of the projected covariances. Decisive: a model is
// present when its log-likelihood ratio against the background-only hypothesis clears a threshold.
#ifndef RECOGNITION_VISION_VIEWS_VIEWS_MATCHER_H_
#define RECOGNITION_VISION_VIEWS_VIEWS_MATCHER_H_

#include <Eigen/Core>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"
#include "vision/stop.h"
#include "vision/views/views_model.h"

namespace vision {

struct ViewsMatchOptions {
  // Global search. Viewing directions on a Fibonacci sphere times rolls about the optical axis
  // (~35 degrees apart at the defaults: the annealed refinement's basin is wider, and refining more
  // hypotheses measured better than a finer grid at the same time), times depths geometrically
  // spaced by depth_step_ratio over [min_depth / depth_margin, max_depth * depth_margin] of the
  // model's training views.
  int view_directions = 40;
  int roll_steps = 10;
  double depth_step_ratio = 1.12;
  double depth_margin = 1.25;
  // Image-translation Hough cell, as a fraction of the object's projected size (2 x 2 cells vote).
  double hough_cell_fraction = 0.12;
  // Local refinement of the best-voted hypotheses: EM over the pose (Gauss-Newton on the expected
  // log-likelihood), the projected covariances first inflated by an extra isotropic sigma of
  // annealing_start_fraction x the projected size, shrunk by annealing_decay per iteration.
  int refined_hypotheses = 160;
  double annealing_start_fraction = 0.35;
  double annealing_decay = 0.75;
  int max_refine_iterations = 40;
  // Log-likelihood ratio (nats) against the background-only hypothesis at and above which the model
  // is present: the middle of the widest gap above the background on recog-bench em's tuning seeds
  // (1001 on: background-only images score 19-26, object images 105-145 but for one missed pose
  // at 27; gap 27-105, middle 66).
  double decision_threshold = 66;
};

struct ViewsDetection {
  bool present = false;
  // log p(points | model, pose) - log p(points | background only), nats; 0 without points.
  double score = 0;
  SE3 camera_from_object;
  double explained_points = 0;  // expected number of points the model's features generate
};

// The best pose of `model` for `points` (pixels of `camera`'s image, e.g. from point_features.h,
// any order, background included) and whether the model is present. INVALID_ARGUMENT if the model
// has no features or a point is not finite; CANCELLED if `stop` asks (polled per viewing
// direction and per refined hypothesis).
absl::StatusOr<ViewsDetection> MatchViewsModel(const ViewsModel& model, const PinholeCamera& camera,
                                               std::span<const Eigen::Vector2d> points,
                                               const ViewsMatchOptions& options = {},
                                               const StopRequested& stop = {});

struct ViewsClassification {
  std::vector<ViewsDetection> detections;  // one per model, in the models' order
  int best = -1;  // the present model of highest score (maximum posterior, equal priors); -1: none
};

// MatchViewsModel for every model, and the decision among them. Errors as MatchViewsModel's.
absl::StatusOr<ViewsClassification> ClassifyViews(std::span<const ViewsModel* const> models,
                                                  const PinholeCamera& camera,
                                                  std::span<const Eigen::Vector2d> points,
                                                  const ViewsMatchOptions& options = {},
                                                  const StopRequested& stop = {});

}  // namespace vision

#endif  // RECOGNITION_VISION_VIEWS_VIEWS_MATCHER_H_
