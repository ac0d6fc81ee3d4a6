#include "server/camera_input.h"

#include <string>
#include <vector>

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

}  // namespace server
