#include "vision/tracking/track_session.h"

#include <utility>

namespace vision {

TrackSession::TrackSession(EdgeTracker tracker, PoseDetector detector, std::optional<SE3> initial,
                           TrackSessionOptions options)
    : tracker_(std::move(tracker)),
      detector_(std::move(detector)),
      options_(options),
      pose_(initial) {}

TrackStep TrackSession::Tracked(const EdgeTrackResult& result) {
  TrackStep step;
  step.state = TrackState::kTracking;
  step.pose = result.pose;
  step.quality = result.matched_fraction;
  step.residual_px = result.residual_px;
  step.contour = result.visible_edges;
  return step;
}

absl::StatusOr<TrackStep> TrackSession::Detect(const cv::Mat& gray, const StopRequested& stop) {
  TrackStep step;
  step.detected = true;
  frames_since_detection_ = 0;
  absl::StatusOr<std::optional<SE3>> found = detector_(gray, stop);
  if (!found.ok()) return found.status();
  if (!found->has_value()) return step;
  tracker_.Reset();
  absl::StatusOr<EdgeTrackResult> tracked = tracker_.Track(gray, **found, stop);
  if (!tracked.ok()) return tracked.status();
  if (tracked->lost) return step;
  step = Tracked(*tracked);
  step.detected = true;
  return step;
}

absl::StatusOr<TrackStep> TrackSession::Step(const cv::Mat& gray, const StopRequested& stop) {
  ++frames_since_detection_;
  absl::StatusOr<TrackStep> step;
  if (!pose_.has_value()) {
    step = Detect(gray, stop);
    if (!step.ok()) return step.status();
    if (step->state == TrackState::kTracking) confirmations_left_ = options_.confirm_frames;
    if (step->state != TrackState::kTracking) {
      step->state = state_ == TrackState::kInitializing ? TrackState::kInitializing
                                                        : TrackState::kLost;
    }
  } else {
    const bool started = state_ != TrackState::kTracking;
    const SE3 predicted = options_.constant_velocity && !started ? velocity_ * *pose_ : *pose_;
    if (started) tracker_.Reset();
    absl::StatusOr<EdgeTrackResult> tracked = tracker_.Track(gray, predicted, stop);
    if (!tracked.ok()) return tracked.status();
    if (tracked->lost) {
      step = TrackStep{};
      step->state = state_ == TrackState::kInitializing ? TrackState::kInitializing
                                                        : TrackState::kLost;
    } else {
      step = Tracked(*tracked);
      const bool confirming = confirmations_left_ > 0;
      if (confirming) --confirmations_left_;
      if (confirming || (options_.redetect_period_frames > 0 &&
                         frames_since_detection_ >= options_.redetect_period_frames)) {
        absl::StatusOr<TrackStep> redetected = Detect(gray, stop);
        if (!redetected.ok()) return redetected.status();
        if (redetected->state == TrackState::kTracking && redetected->quality > step->quality) {
          step = *std::move(redetected);
        } else {
          step->detected = true;
          // The detection's try left its polarities in the tracker: relearn them next frame.
          tracker_.Reset();
        }
      }
    }
  }
  if (step->state == TrackState::kTracking) {
    velocity_ = pose_.has_value() && state_ == TrackState::kTracking
                    ? step->pose * pose_->Inverse()
                    : SE3();
    pose_ = step->pose;
  } else {
    pose_.reset();  // a pose that does not hold (tracked or given) is no start: detect instead
  }
  state_ = step->state;
  return step;
}

}  // namespace vision
