// The 6D pose of a recognised planar object (Kim and Kweon, section IV): its anchor points mapped
// into the scene by the recognised homography give an initial pose, refined by Gauss-Newton on the
// homography's inliers.
#ifndef RECOGNITION_VISION_PLANAR_PLANAR_POSE_H_
#define RECOGNITION_VISION_PLANAR_PLANAR_POSE_H_

#include <array>
#include <optional>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"
#include "vision/planar/planar_model.h"
#include "vision/planar/planar_recognizer.h"
#include "vision/stop.h"

namespace vision {

// Where the model image lies in the object's frame.
// - With the model's 4 image points and 4 CAD points (a face of a CAD model): the plane through
//   the CAD points, each model pixel placed by the homography from the image points to that plane.
// - Without: the plane z = 0, origin at the image's centre, x right and y down as in the image,
//   z away from the viewer who sees the picture frontally, metres from width_m.
class PlanarObjectFrame {
 public:
  // INVALID_ARGUMENT if the CAD points are not 4 coplanar points (within 1 % of their extent) in
  // general position, or the image points are not 4 points no 3 of which are collinear.
  static absl::StatusOr<PlanarObjectFrame> Create(const PlanarModel& model);

  // The object-frame point a model-image pixel shows.
  Eigen::Vector3d ToObject(const Point2d& model_pixel) const;

  // The 4 points whose images the homography gives the initial pose from, model pixels and object
  // frame: the CAD correspondences, or the image's corners.
  const std::array<Point2d, 4>& anchor_pixels() const { return anchor_pixels_; }
  const std::array<Eigen::Vector3d, 4>& anchor_points() const { return anchor_points_; }

 private:
  PlanarObjectFrame() = default;
  Eigen::Matrix3d pixel_to_plane_;  // homography: model pixel -> (a, b) plane coordinates
  Eigen::Vector3d origin_, axis_a_, axis_b_;
  std::array<Point2d, 4> anchor_pixels_{};
  std::array<Eigen::Vector3d, 4> anchor_points_{};
};

// Checks a model's CAD correspondences as PlanarObjectFrame::Create does, for learning.
absl::Status CheckPlanarCadPoints(const PlanarModel& model);

struct PlanarPoseOptions {
  int refine_iterations = 10;  // Gauss-Newton on the inliers (stops earlier once converged)
};

struct PlanarPose {
  SE3 camera_from_object;
  double rms_px = 0;  // reprojection error over the inliers after refinement
  int points = 0;     // inliers used
  // Reprojection RMS of the other solution of the plane's two-fold ambiguity (infinite when it lies
  // behind the camera): close to rms_px means the pose's tilt is uncertain (a far, frontal plane).
  double alternative_rms_px = 0;
};

// The pose of `detection` (a present one, with its inliers) of `frame`'s model seen by `camera`.
// The initial pose is the plane-pose solution (IPPE, Collins and Bartoli 2014) of the anchor points
// mapped by the homography that has every anchor and inlier in front of the camera and the smaller
// reprojection error over the inliers. FAILED_PRECONDITION when the detection has no inliers or no
// solution puts the object in front of the camera.
absl::StatusOr<PlanarPose> EstimatePlanarPose(const PlanarObjectFrame& frame,
                                              const PlanarDetection& detection,
                                              const PinholeCamera& camera,
                                              const PlanarPoseOptions& options = {});

// Recognises the catalogue's objects in `gray` and returns the pose of the best present instance
// of the entry `entry` (in `frame`, that entry's model frame) that has one; nullopt when there is
// none. The detector of tracking: the first pose of a stream and the pose after a loss.
absl::StatusOr<std::optional<PlanarPose>> FindPlanarPose(const PlanarCatalogue& catalogue,
                                                         int entry,
                                                         const PlanarObjectFrame& frame,
                                                         const PinholeCamera& camera,
                                                         const cv::Mat& gray,
                                                         const StopRequested& stop = {});

}  // namespace vision

#endif  // RECOGNITION_VISION_PLANAR_PLANAR_POSE_H_
