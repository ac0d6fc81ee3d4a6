// Calibration targets a camera sees at each hand-eye station, and the target's pose from one
// image: a chessboard (OpenCV's corner finder, as ViSP's and OpenCV's calibration tools use it) or
// an AprilTag 36h11 (OpenCV contrib's aruco detector).
#ifndef RECOGNITION_VISION_CALIBRATION_CALIBRATION_TARGET_H_
#define RECOGNITION_VISION_CALIBRATION_CALIBRATION_TARGET_H_

#include <variant>

#include <opencv2/core/mat.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"

namespace vision {

// Target frame: origin at the first inner corner, x along a row of corners, y along a column,
// z into the board (OpenCV's calibration convention).
struct ChessboardTarget {
  int inner_columns = 0;  // corners along a row, e.g. 9 for a board of 10 x 7 squares
  int inner_rows = 0;
  double square_m = 0;    // side of one square, metres
};

// Target frame: origin at the tag's centre, x to its right, y down, z into the tag (as the
// chessboard's), its side `size_m` the black border's outer edge.
struct AprilTagTarget {
  double size_m = 0;
  int id = -1;  // the tag to use; -1: the only 36h11 tag in view
};

using CalibrationTarget = std::variant<ChessboardTarget, AprilTagTarget>;

// INVALID_ARGUMENT unless a chessboard has 2 to 64 inner corners each way (and is not square,
// whose orientation a corner finder cannot tell), a finite square in (0, 1] m, or a tag a finite
// size in (0, 1] m and an id in [-1, 586].
absl::Status CheckCalibrationTarget(const CalibrationTarget& target);

struct TargetObservation {
  SE3 camera_from_target;
  double rms_px = 0;  // reprojection error of the target's points at that pose
  int points = 0;     // corners used
};

// Finds `target` in an 8-bit gray image and its pose by PnP (Levenberg-Marquardt on the
// reprojection error, lens distortion included). NOT_FOUND when the target is not in view (or,
// for a tag with id -1, when several tags are); INVALID_ARGUMENT for a bad target or image.
absl::StatusOr<TargetObservation> FindTargetPose(const cv::Mat& gray, const PinholeCamera& camera,
                                                 const CalibrationTarget& target);

}  // namespace vision

#endif  // RECOGNITION_VISION_CALIBRATION_CALIBRATION_TARGET_H_
