// Hand-eye data for recog-bench handeye and the tests: the exact synthetic set of
// ../shared/data/calib/handeye_synthetic_gt, ViSP-layout robot sets (poses + pictures), and seeded
// synthetic rigs with pose noise.
#ifndef RECOGNITION_BENCH_HANDEYE_DATASET_H_
#define RECOGNITION_BENCH_HANDEYE_DATASET_H_

#include <filesystem>
#include <vector>

#include "absl/status/statusor.h"
#include "vision/calibration/calibration_target.h"
#include "vision/calibration/hand_eye.h"
#include "vision/geometry/se3.h"

namespace bench {

struct HandEyeSet {
  std::vector<vision::HandEyeStation> stations;
  vision::SE3 truth;   // gripper_from_camera (eye in hand) or base_from_camera; identity if unknown
  vision::SE3 target;  // base_from_target or gripper_from_target, for synthetic rigs
};

// poses.txt: a "# GT" line of the 16 values of T_cam2gripper and one line per station (index,
// R_gripper2base 9, t 3, R_target2cam 9, t 3). INVALID_ARGUMENT for anything else.
absl::StatusOr<HandEyeSet> LoadSyntheticGroundTruth(const std::filesystem::path& poses_txt);

// A ViSP-layout folder (*_rPe_N.yaml + *_image-N.png + *camera*.xml): each picture's target pose
// by vision::FindTargetPose. Pictures without the target are left out; `skipped` counts them.
absl::StatusOr<HandEyeSet> LoadRobotSet(const std::filesystem::path& dir,
                                        const vision::CalibrationTarget& target, int* skipped);

// ViSP's published eMc for handeye_eye_in_hand (reference_eMc_visp_doc.txt, 4x4 row-major).
absl::StatusOr<vision::SE3> LoadReferenceTransform(const std::filesystem::path& file);

struct RigNoise {
  double rotation_deg = 0;  // per axis, on each camera_from_target
  double translation_m = 0;
};

// `stations` random robot poses (rotations of ~45 deg about random axes, 0.3 m moves) of a rig
// with a random camera mount and target, seeded; the target poses exact, then perturbed by
// `noise` (a random twist on the left).
HandEyeSet SyntheticRig(vision::HandEyeSetup setup, int stations, unsigned seed,
                        const RigNoise& noise = {});

}  // namespace bench

#endif  // RECOGNITION_BENCH_HANDEYE_DATASET_H_
