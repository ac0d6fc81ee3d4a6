#include "server/camera_input.h"

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "absl/strings/str_cat.h"

namespace server {

absl::StatusOr<vision::PinholeCamera> CameraFromProto(
    const recognition::v1::CameraIntrinsics& intrinsics, absl::string_view field, int width,
    int height) {
  const std::vector<double> distortion(intrinsics.distortion().begin(),
                                       intrinsics.distortion().end());
  absl::StatusOr<vision::PinholeCamera> camera =
      vision::PinholeCamera::Create(intrinsics.fx(), intrinsics.fy(), intrinsics.cx(),
                                    intrinsics.cy(), distortion, width, height);
  if (!camera.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", std::string(camera.status().message())));
  }
  return camera;
}

absl::StatusOr<vision::SE3> PoseFromProto(const recognition::v1::Pose& pose,
                                          absl::string_view field) {
  if (pose.rotation_size() != 9 || pose.translation_size() != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": 9 rotation and 3 translation values, got ", pose.rotation_size(),
                     " and ", pose.translation_size()));
  }
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = pose.rotation(i);
  for (int i = 0; i < 3; ++i) t(i) = pose.translation(i);
  if (!r.allFinite() || !t.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat(field, " must be finite"));
  }
  if ((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 ||
      r.determinant() < 0) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".rotation is not a rotation matrix"));
  }
  return vision::SE3(vision::NearestRotation(r), t);
}

}  // namespace server
