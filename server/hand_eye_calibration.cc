#include "server/hand_eye_calibration.h"

#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "server/camera_input.h"
#include "server/image_input.h"
#include "server/model_family.h"
#include "vision/calibration/calibration_target.h"
#include "vision/calibration/hand_eye.h"

namespace server {

namespace rv1 = recognition::v1;

namespace {

absl::StatusOr<vision::CalibrationTarget> TargetFromProto(const rv1::CalibrationTarget& target) {
  vision::CalibrationTarget out;
  switch (target.kind_case()) {
    case rv1::CalibrationTarget::kChessboard: {
      const rv1::Chessboard& board = target.chessboard();
      // Clamped so that a huge uint32 stays huge instead of wrapping negative.
      out = vision::ChessboardTarget{
          .inner_columns = static_cast<int>(std::min<uint32_t>(board.inner_columns(), 1u << 20)),
          .inner_rows = static_cast<int>(std::min<uint32_t>(board.inner_rows(), 1u << 20)),
          .square_m = board.square_m()};
      break;
    }
    case rv1::CalibrationTarget::kApriltag:
      out = vision::AprilTagTarget{.size_m = target.apriltag().size_m(),
                                   .id = target.apriltag().id()};
      break;
    default:
      return absl::InvalidArgumentError(
          "target is required when stations carry images: a chessboard or an apriltag");
  }
  if (absl::Status s = vision::CheckCalibrationTarget(out); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("target: ", std::string(s.message())));
  }
  return out;
}

// The camera_from_target of one picture station; NOT_FOUND (a skipped station) when the target is
// not in it.
absl::StatusOr<vision::TargetObservation> ObserveTarget(const rv1::CalibrateHandEyeRequest& request,
                                                        int index,
                                                        const vision::CalibrationTarget& target,
                                                        int64_t max_image_pixels) {
  const std::string field = absl::StrCat("stations[", index, "].image");
  absl::StatusOr<cv::Mat> gray =
      GrayFromProto(request.stations(index).image(), field, max_image_pixels);
  if (!gray.ok()) return gray.status();
  absl::StatusOr<vision::PinholeCamera> camera =
      CameraFromProto(request.intrinsics(), "intrinsics", gray->cols, gray->rows);
  if (!camera.ok()) return camera.status();
  return vision::FindTargetPose(*gray, *camera, target);
}

}  // namespace

absl::Status CalibrateHandEye(const rv1::CalibrateHandEyeRequest& request,
                              int64_t max_image_pixels, const vision::StopRequested& stop,
                              rv1::CalibrateHandEyeResponse& response) {
  const int n = request.stations_size();
  if (n < 3 || n > kMaxHandEyeStations) {
    return absl::InvalidArgumentError(absl::StrCat(
        "stations: 3 to ", kMaxHandEyeStations, " robot stations, got ", n));
  }
  bool any_image = false;
  for (const rv1::HandEyeStation& s : request.stations()) {
    any_image |= s.view_case() == rv1::HandEyeStation::kImage;
  }
  vision::CalibrationTarget target;
  if (any_image) {
    absl::StatusOr<vision::CalibrationTarget> t = TargetFromProto(request.target());
    if (!t.ok()) return t.status();
    target = *t;
    if (!request.has_intrinsics()) {
      return absl::InvalidArgumentError("intrinsics are required when stations carry images");
    }
  }

  std::vector<vision::HandEyeStation> stations;
  std::vector<int> used;  // request index of each station passed to the solver
  for (int i = 0; i < n; ++i) {
    const rv1::HandEyeStation& s = request.stations(i);
    rv1::HandEyeStationResult& result = *response.add_stations();
    if (!s.has_base_from_gripper()) {
      return absl::InvalidArgumentError(
          absl::StrCat("stations[", i, "].base_from_gripper is required"));
    }
    absl::StatusOr<vision::SE3> robot =
        PoseFromProto(s.base_from_gripper(), absl::StrCat("stations[", i, "].base_from_gripper"));
    if (!robot.ok()) return robot.status();
    vision::SE3 camera_from_target;
    if (s.view_case() == rv1::HandEyeStation::kCameraFromTarget) {
      absl::StatusOr<vision::SE3> pose = PoseFromProto(
          s.camera_from_target(), absl::StrCat("stations[", i, "].camera_from_target"));
      if (!pose.ok()) return pose.status();
      camera_from_target = *pose;
    } else if (s.view_case() == rv1::HandEyeStation::kImage) {
      if (stop()) return absl::CancelledError("hand-eye calibration stopped");
      absl::StatusOr<vision::TargetObservation> seen =
          ObserveTarget(request, i, target, max_image_pixels);
      if (absl::IsNotFound(seen.status())) {
        result.set_skipped_reason(std::string(seen.status().message()));
        continue;
      }
      if (!seen.ok()) return seen.status();
      camera_from_target = seen->camera_from_target;
      result.set_target_rms_px(seen->rms_px);
    } else {
      return absl::InvalidArgumentError(
          absl::StrCat("stations[", i, "]: camera_from_target or image is required"));
    }
    stations.push_back({*robot, camera_from_target});
    used.push_back(i);
  }
  if (stations.size() < 3) {
    std::vector<std::string> reasons;
    for (int i = 0; i < n; ++i) {
      if (!response.stations(i).skipped_reason().empty()) {
        reasons.push_back(absl::StrCat(i, ": ", response.stations(i).skipped_reason()));
      }
    }
    return absl::InvalidArgumentError(absl::StrCat(
        "only ", stations.size(), " of ", n, " stations show the target (3 needed); skipped ",
        absl::StrJoin(reasons, "; ")));
  }

  vision::HandEyeOptions options;
  options.setup = request.setup() == rv1::HAND_EYE_SETUP_EYE_TO_HAND
                      ? vision::HandEyeSetup::kEyeToHand
                      : vision::HandEyeSetup::kEyeInHand;
  switch (request.method()) {
    case rv1::HAND_EYE_METHOD_PARK: options.method = vision::HandEyeMethod::kParkMartin; break;
    case rv1::HAND_EYE_METHOD_DANIILIDIS:
      options.method = vision::HandEyeMethod::kDaniilidis;
      break;
    default: options.method = vision::HandEyeMethod::kTsaiLenz; break;
  }
  absl::StatusOr<vision::HandEyeResult> solved = vision::CalibrateHandEye(stations, options);
  if (!solved.ok()) {
    if (static_cast<int>(used.size()) == n) return solved.status();
    // The solver numbers the stations it was given; say which request stations those are.
    return absl::Status(solved.status().code(),
                        absl::StrCat(solved.status().message(),
                                     " (station numbers count the stations showing the target: "
                                     "request stations ", absl::StrJoin(used, ", "), ")"));
  }
  PoseToProto(solved->transform.rotation(), solved->transform.translation(),
              *response.mutable_transform());
  PoseToProto(solved->target.rotation(), solved->target.translation(),
              *response.mutable_target());
  response.set_frame(options.setup == vision::HandEyeSetup::kEyeInHand ? "gripper_from_camera"
                                                                       : "base_from_camera");
  response.set_stations_used(static_cast<uint32_t>(stations.size()));
  response.set_residual_rotation_deg(solved->residual_rotation_deg);
  response.set_residual_translation_m(solved->residual_translation_m);
  for (size_t k = 0; k < used.size(); ++k) {
    rv1::HandEyeStationResult& result = *response.mutable_stations(used[k]);
    result.set_used(true);
    result.set_residual_rotation_deg(solved->residuals[k].rotation_deg);
    result.set_residual_translation_m(solved->residuals[k].translation_m);
  }
  return absl::OkStatus();
}

}  // namespace server
