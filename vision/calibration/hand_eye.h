// Hand-eye calibration: the fixed transform between a robot's gripper and a camera, from stations
// where the robot's pose and the camera's view of a fixed calibration target are both known
// (Denzler et al. section 2 after Tsai and Lenz 1989, with Park and Martin 1994 and Daniilidis 1999
// to compare). Each pair of stations i, j gives a motion A X = X B of the gripper (A) and of the
// camera (B); X solves all of them at once.
#ifndef RECOGNITION_VISION_CALIBRATION_HAND_EYE_H_
#define RECOGNITION_VISION_CALIBRATION_HAND_EYE_H_

#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "vision/geometry/se3.h"

namespace vision {

enum class HandEyeSetup {
  kEyeInHand,  // camera on the gripper, target fixed in the world: X = gripper_from_camera
  kEyeToHand,  // camera fixed in the world, target on the gripper: X = base_from_camera
};

enum class HandEyeMethod {
  kTsaiLenz,    // modified Rodrigues vectors, linear least squares (the seed's eq. 1-3)
  kParkMartin,  // rotation logs aligned by orthogonal Procrustes, then the same translation step
  kDaniilidis,  // dual quaternions, rotation and translation together by one SVD
};

// One robot station: where the robot put its gripper, and where the camera saw the target.
struct HandEyeStation {
  SE3 base_from_gripper;   // the robot's forward kinematics (p_base = R p_gripper + t)
  SE3 camera_from_target;  // the target's pose in the camera (e.g. FindTargetPose)
};

struct HandEyeOptions {
  HandEyeSetup setup = HandEyeSetup::kEyeInHand;
  HandEyeMethod method = HandEyeMethod::kTsaiLenz;
  // A motion whose gripper rotation is under this carries no rotation information (and makes the
  // linear systems ill-conditioned): it is left out. The "rotations under a degree".
  double min_motion_rotation_deg = 1.0;
  // All kept motions' rotation axes within this of one line leave the rotation about that line
  // unobservable: refused rather than answered.
  double min_axis_spread_deg = 2.0;
  // A gripper and camera motion of one pair must turn by the same angle (A and B are similar).
  // Pairs differing by more than this mean poses in the wrong convention or order: refused,
  // naming the stations. Real data differs by up to 1.6 deg (docs/results.md); swapped or inverted
  // poses by tens.
  double max_angle_mismatch_deg = 5.0;
};

// Agreement of one station with the answer: the target pose this station implies (through the
// robot pose, X and its camera pose) against the consensus of all stations.
struct HandEyeStationResidual {
  double rotation_deg = 0;
  double translation_m = 0;
};

struct HandEyeResult {
  // kEyeInHand: gripper_from_camera; kEyeToHand: base_from_camera (p_frame = R p_camera + t).
  SE3 transform;
  // The target in the fixed frame the stations agree on: kEyeInHand base_from_target,
  // kEyeToHand gripper_from_target (their mean).
  SE3 target;
  std::vector<HandEyeStationResidual> residuals;  // one per station, in input order
  double residual_rotation_deg = 0;   // mean over stations
  double residual_translation_m = 0;  // mean over stations
  int motions_used = 0;               // station pairs kept
};

// Solves A X = X B over every pair of stations with `options.method`.
// INVALID_ARGUMENT, saying which, for: fewer than 3 stations; non-finite poses or rotations that
// are not rotations (|R^T R - I| or det off by more than 1e-6); every motion under
// min_motion_rotation_deg; rotation axes spread under min_axis_spread_deg; a pair whose gripper
// and camera rotation angles differ by more than max_angle_mismatch_deg.
absl::StatusOr<HandEyeResult> CalibrateHandEye(std::span<const HandEyeStation> stations,
                                               const HandEyeOptions& options = {});

// "tsai", "park", "daniilidis".
std::string HandEyeMethodName(HandEyeMethod method);

}  // namespace vision

#endif  // RECOGNITION_VISION_CALIBRATION_HAND_EYE_H_
