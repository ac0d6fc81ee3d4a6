// Tracking sequences in the layout of ViSP's generic-rgbd-blender tutorial data
// (../shared/data/tracking/teabox_blender): colour frames, per-frame ground-truth poses, the
// camera's intrinsics, a CAD model and the 3D points a user clicks to initialise.
#ifndef RECOGNITION_BENCH_TRACK_DATASET_H_
#define RECOGNITION_BENCH_TRACK_DATASET_H_

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"
#include "vision/io/camera_file.h"
#include "vision/tracking/cad_model.h"

namespace bench {

struct TrackDataset {
  std::string dir;
  // color/NNNN_L.<ext>, sorted by NNNN; frame_numbers[i] is the NNNN of frame_paths[i].
  std::vector<std::string> frame_paths;
  std::vector<int> frame_numbers;
  // ground-truth/Camera_L_NNNN.txt for every frame, as camera-from-object (cMo, metres); empty when
  // the dataset has no ground-truth folder.
  std::vector<vision::SE3> gt_poses;
  vision::CameraFile camera_file;  // Camera_L.xml as read
  vision::PinholeCamera camera;    // the same, validated
  std::string model_path;          // model/<name>.cao
  vision::CadModel model;
  std::vector<Eigen::Vector3d> init_points;  // model/<name>.init, object frame, metres
};

// Loads `dir`. NOT_FOUND naming the file for a missing color/ folder (or one without any
// NNNN_L frame), Camera_L.xml, model/*.cao or model/*.init, and for a frame's ground truth when the
// ground-truth/ folder exists but lacks it. INVALID_ARGUMENT naming the file for anything
// malformed: two frames with one number, several .cao or .init files, a camera file without an
// image size, a pose, camera, model or init file that fails to parse. Frames are listed, not
// decoded.
absl::StatusOr<TrackDataset> LoadTrackDataset(const std::string& dir);

// A 4x4 row-major pose as text (16 numbers separated by white space; ViSP's cMo files).
// INVALID_ARGUMENT unless there are exactly 16 finite numbers, the last row is 0 0 0 1, and the
// upper-left 3x3 is within 1e-3 (Frobenius) of a rotation, which is then replaced by the nearest
// rotation (the files hold single-precision values).
absl::StatusOr<vision::SE3> ParsePoseText(std::string_view text);

// ViSP's .init file: a point count, then that many "X Y Z" lines; "#" starts a comment.
// INVALID_ARGUMENT for a count outside [1, 1000], more than the text could hold, a non-finite
// coordinate, too few or too many numbers.
absl::StatusOr<std::vector<Eigen::Vector3d>> ParseInitPoints(std::string_view text);

}  // namespace bench

#endif  // RECOGNITION_BENCH_TRACK_DATASET_H_
