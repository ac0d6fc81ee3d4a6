// Camera intrinsics files as robotics teams have them: OpenCV's calibration output (YAML or XML,
// `camera_matrix` and `distortion_coefficients`, as cv::FileStorage writes them) and ViSP's camera
// XML (`<camera><image_width>...<model><type>perspectiveProjWithoutDistortion|WithDistortion
// </type><px><py><u0><v0>[<kud>]`).
#ifndef RECOGNITION_VISION_IO_CAMERA_FILE_H_
#define RECOGNITION_VISION_IO_CAMERA_FILE_H_

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace vision {

// Plain numbers as read; vision::PinholeCamera::Create validates them.
struct CameraFile {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::vector<double> distortion;  // OpenCV order k1 k2 p1 p2 [k3]; empty: none
  int width = 0, height = 0;       // 0 when the file does not say
};

// Reads `text` (the file's bytes; its format is recognised from the content, not the name):
// OpenCV storage (YAML, XML or JSON; also ROS camera_info YAML, which uses the same keys), ViSP's
// camera XML, or ViSP's tracker settings XML (<conf><camera> with px py u0 v0). When a ViSP file
// has both models, the one with distortion is read. ViSP's kud (undistorted -> distorted,
// u = u0 + px x (1 + kud r^2)) is exactly OpenCV's k1 and is returned as {kud, 0, 0, 0}; kdu, its
// separately fitted approximate inverse, is not needed and not read.
// INVALID_ARGUMENT naming what is missing or malformed: no camera matrix, a matrix that is not 3x3
// or has skew, non-finite or non-positive focal lengths, a distortion vector of other than 4 or 5
// values (8, 12, 14: OpenCV's rational, thin-prism and tilted models, refused as not supported),
// a fisheye model (ROS equidistant, ViSP Kannala-Brandt), malformed or truncated text, a file over
// 1 MB.
absl::StatusOr<CameraFile> ParseCameraFile(std::string_view text);

}  // namespace vision

#endif  // RECOGNITION_VISION_IO_CAMERA_FILE_H_
