// Turns the API's CameraIntrinsics and Pose into vision's camera and rigid motion. Internal to the
// service.
#ifndef RECOGNITION_SERVER_CAMERA_INPUT_H_
#define RECOGNITION_SERVER_CAMERA_INPUT_H_

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "recognition/v1/recognition.pb.h"
#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"

namespace server {

// The camera of `intrinsics` for images of width x height. INVALID_ARGUMENT, naming `field`, for
// non-positive or non-finite focal lengths, a non-finite value, or a distortion list of other than
// 0, 4 or 5 coefficients.
absl::StatusOr<vision::PinholeCamera> CameraFromProto(
    const recognition::v1::CameraIntrinsics& intrinsics, absl::string_view field, int width,
    int height);

// The pose a client sent: 9 + 3 finite values, the rotation orthonormal to 1e-3 with determinant
// > 0 (then made exactly orthonormal). INVALID_ARGUMENT naming `field` otherwise.
absl::StatusOr<vision::SE3> PoseFromProto(const recognition::v1::Pose& pose,
                                          absl::string_view field);

}  // namespace server

#endif  // RECOGNITION_SERVER_CAMERA_INPUT_H_
