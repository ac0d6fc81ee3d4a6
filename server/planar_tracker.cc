#include "server/planar_tracker.h"

#include <cmath>
#include <optional>
#include <string>
#include <utility>

#include <Eigen/Core>

#include "absl/strings/str_cat.h"
#include "server/camera_input.h"
#include "server/image_input.h"
#include "vision/geometry/se3.h"
#include "vision/planar/planar_pose.h"
#include "vision/tracking/cad_model.h"
#include "vision/tracking/edge_tracker.h"
#include "vision/tracking/track_session.h"

namespace server {

namespace rv1 = recognition::v1;

namespace {

rv1::TrackState StateToProto(vision::TrackState state) {
  switch (state) {
    case vision::TrackState::kInitializing: return rv1::TRACK_STATE_INITIALIZING;
    case vision::TrackState::kTracking: return rv1::TRACK_STATE_TRACKING;
    case vision::TrackState::kLost: return rv1::TRACK_STATE_LOST;
  }
  return rv1::TRACK_STATE_UNSPECIFIED;
}

class PlanarFrameTracker final : public FrameTracker {
 public:
  PlanarFrameTracker(std::shared_ptr<const vision::PlanarCatalogue> catalogue,
                     vision::PlanarObjectFrame object_frame, vision::CadModel cad,
                     rv1::CameraIntrinsics intrinsics, std::optional<vision::SE3> initial,
                     vision::TrackSessionOptions options, int64_t max_image_pixels,
                     AdmitStreamWork admit)
      : catalogue_(std::move(catalogue)),
        object_frame_(std::move(object_frame)),
        cad_(std::move(cad)),
        intrinsics_(std::move(intrinsics)),
        initial_(initial),
        options_(options),
        max_image_pixels_(max_image_pixels),
        admit_(std::move(admit)) {}

  absl::Status Track(const rv1::Image& frame, int frames_dropped,
                     const vision::StopRequested& stop, rv1::TrackResponse& response) override {
    absl::StatusOr<cv::Mat> gray = GrayFromProto(frame, "frame", max_image_pixels_);
    if (!gray.ok()) return gray.status();
    if (!session_.has_value()) {
      if (absl::Status s = Start(gray->cols, gray->rows); !s.ok()) return s;
    } else if (gray->cols != width_ || gray->rows != height_) {
      return absl::InvalidArgumentError(absl::StrCat("frame is ", gray->cols, "x", gray->rows,
                                                     "; this stream's frames are ", width_, "x",
                                                     height_));
    }
    absl::StatusOr<vision::TrackStep> step = session_->Step(*gray, stop, frames_dropped);
    if (!step.ok()) return step.status();
    response.set_state(StateToProto(step->state));
    response.set_tracked(step->state == vision::TrackState::kTracking);
    response.set_detected(step->detected);
    if (step->state != vision::TrackState::kTracking) return absl::OkStatus();
    PoseToProto(step->pose.rotation(), step->pose.translation(), *response.mutable_pose());
    response.set_quality(step->quality);
    response.set_residual_px(step->residual_px);
    for (const vision::ImageSegment& s : step->contour) {
      for (const Eigen::Vector2d& p : {s.a, s.b}) {
        rv1::Point2& q = *response.add_contour();
        q.set_x(p.x());
        q.set_y(p.y());
      }
    }
    return absl::OkStatus();
  }

 private:
  // The camera is known once the first frame gives the image size.
  absl::Status Start(int width, int height) {
    absl::StatusOr<vision::PinholeCamera> camera =
        CameraFromProto(intrinsics_, "intrinsics", width, height);
    if (!camera.ok()) return camera.status();
    vision::PoseDetector detect = [catalogue = catalogue_, object_frame = object_frame_,
                                   camera = *camera,
                                   admit = options_.background_detection ? admit_ : nullptr](
                                      const cv::Mat& gray, const vision::StopRequested& stop)
        -> absl::StatusOr<std::optional<vision::SE3>> {
      // In the frame's turn the frame's ticket covers the detection; beside it, it takes its own.
      std::optional<AdmissionGate::Ticket> ticket;
      if (admit) {
        absl::StatusOr<AdmissionGate::Ticket> admitted = admit(stop);
        if (!admitted.ok()) {
          if (absl::IsCancelled(admitted.status())) return admitted.status();
          return std::nullopt;  // a busy server: tried again on a later frame
        }
        ticket.emplace(*std::move(admitted));
      }
      absl::StatusOr<std::optional<vision::PlanarPose>> found =
          vision::FindPlanarPose(*catalogue, 0, object_frame, camera, gray, stop);
      if (!found.ok()) return found.status();
      if (!found->has_value()) return std::nullopt;
      return (*found)->camera_from_object;
    };
    session_.emplace(vision::EdgeTracker(cad_, *camera), std::move(detect), initial_, options_);
    width_ = width;
    height_ = height;
    return absl::OkStatus();
  }

  const std::shared_ptr<const vision::PlanarCatalogue> catalogue_;
  const vision::PlanarObjectFrame object_frame_;
  const vision::CadModel cad_;
  const rv1::CameraIntrinsics intrinsics_;
  const std::optional<vision::SE3> initial_;
  const vision::TrackSessionOptions options_;
  const int64_t max_image_pixels_;
  const AdmitStreamWork admit_;
  std::optional<vision::TrackSession> session_;
  int width_ = 0, height_ = 0;
};

}  // namespace

absl::StatusOr<std::optional<vision::CadModel>> StoredCadModel(const vision::PlanarModel& model) {
  if (model.cad_model.empty() || model.cad_format != "cao") return std::nullopt;
  absl::StatusOr<vision::CadModel> cad = vision::ParseCao(model.cad_model);
  if (!cad.ok()) {
    return absl::FailedPreconditionError(
        absl::StrCat("the object's CAD model: ", std::string(cad.status().message())));
  }
  return *std::move(cad);
}

absl::StatusOr<std::unique_ptr<FrameTracker>> MakePlanarFrameTracker(
    std::shared_ptr<const vision::PlanarCatalogue> catalogue, const rv1::TrackRequest& first,
    int64_t max_image_pixels, AdmitStreamWork admit) {
  const vision::PlanarModel& model = *catalogue->entries().front().model;
  absl::StatusOr<std::optional<vision::CadModel>> cad = StoredCadModel(model);
  if (!cad.ok()) return cad.status();
  if (!cad->has_value()) {
    return absl::FailedPreconditionError(
        "the object has no CAD model to track: learn it with planar.cad_model (a ViSP .cao) and "
        "the 4 image_points and cad_points that tie the picture to it");
  }
  absl::StatusOr<vision::PlanarObjectFrame> object_frame = vision::PlanarObjectFrame::Create(model);
  if (!object_frame.ok()) return absl::FailedPreconditionError(object_frame.status().message());
  if (!first.has_intrinsics()) {
    return absl::InvalidArgumentError("intrinsics is required in the first message");
  }
  // Checked now, with a placeholder size, so a bad camera ends the stream before any frame.
  if (absl::Status s = CameraFromProto(first.intrinsics(), "intrinsics", 1, 1).status(); !s.ok()) {
    return s;
  }
  std::optional<vision::SE3> initial;
  if (first.has_initial_pose()) {
    absl::StatusOr<vision::SE3> pose = PoseFromProto(first.initial_pose(), "initial_pose");
    if (!pose.ok()) return pose.status();
    initial = *pose;
  }
  vision::TrackSessionOptions options;
  options.redetect_period_frames = static_cast<int>(first.redetect_period_frames());
  if (!rv1::DetectionMode_IsValid(first.detection())) {
    return absl::InvalidArgumentError(
        absl::StrCat("detection: no mode ", static_cast<int>(first.detection())));
  }
  options.background_detection = first.detection() != rv1::DETECTION_MODE_IN_FRAME;
  return std::make_unique<PlanarFrameTracker>(std::move(catalogue), *std::move(object_frame),
                                              std::move(**cad), first.intrinsics(), initial,
                                              options, max_image_pixels, std::move(admit));
}

}  // namespace server
