#include "server/contour_tracker.h"

#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/strings/str_cat.h"
#include "server/image_input.h"
#include "vision/contour/snake.h"

namespace server {

namespace rv1 = recognition::v1;

namespace {

rv1::TrackState StateToProto(vision::ContourState state) {
  switch (state) {
    case vision::ContourState::kSearching: return rv1::TRACK_STATE_INITIALIZING;
    case vision::ContourState::kTracking: return rv1::TRACK_STATE_TRACKING;
    case vision::ContourState::kLost: return rv1::TRACK_STATE_LOST;
  }
  return rv1::TRACK_STATE_UNSPECIFIED;
}

class ContourFrameTracker final : public FrameTracker {
 public:
  explicit ContourFrameTracker(int64_t max_image_pixels) : max_image_pixels_(max_image_pixels) {}

  // The snake's search follows the contour's own motion; drops do not change it.
  absl::Status Track(const rv1::Image& frame, int /*frames_dropped*/,
                     const vision::StopRequested& stop, rv1::TrackResponse& response) override {
    absl::StatusOr<cv::Mat> gray = GrayFromProto(frame, "frame", max_image_pixels_);
    if (!gray.ok()) return gray.status();
    absl::StatusOr<vision::ContourStep> step = tracker_.Step(*gray, stop);
    if (!step.ok()) return step.status();
    response.set_state(StateToProto(step->state));
    response.set_tracked(step->state == vision::ContourState::kTracking);
    response.set_detected(step->attention_ran);
    response.set_quality(step->quality);
    for (const cv::Point2d& p : step->contour) {
      rv1::Point2& q = *response.add_polygon();
      q.set_x(p.x);
      q.set_y(p.y);
    }
    if (!step->region.empty()) {
      rv1::Region& region = *response.mutable_region();
      region.set_x(step->region.x);
      region.set_y(step->region.y);
      region.set_width(step->region.width);
      region.set_height(step->region.height);
    }
    return absl::OkStatus();
  }

 private:
  const int64_t max_image_pixels_;
  vision::ContourTracker tracker_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<FrameTracker>> StartContourTracking(const rv1::TrackRequest& first,
                                                                   int64_t max_image_pixels) {
  if (!first.object_id().empty() || first.version() != 0 || first.has_initial_pose() ||
      first.redetect_period_frames() != 0 ||
      first.detection() != rv1::DETECTION_MODE_UNSPECIFIED) {
    return absl::InvalidArgumentError(
        "mode CONTOUR follows whatever moves: object_id, version, initial_pose, "
        "redetect_period_frames and detection belong to mode OBJECT");
  }
  return std::make_unique<ContourFrameTracker>(max_image_pixels);
}

}  // namespace server
