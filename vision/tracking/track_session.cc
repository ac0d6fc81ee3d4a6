#include "vision/tracking/track_session.h"

#include <algorithm>
#include <cstdint>
#include <deque>
#include <mutex>
#include <utility>

#include "absl/strings/str_cat.h"

namespace vision {

TrackSession::TrackSession(EdgeTracker tracker, PoseDetector detector, std::optional<SE3> initial,
                           TrackSessionOptions options)
    : tracker_(std::move(tracker)),
      trial_(tracker_.model(), tracker_.camera(), tracker_.options()),
      detector_(std::move(detector)),
      options_(options),
      pose_(initial) {}

TrackSession::~TrackSession() {
  cancel_background_ = true;
  if (background_.valid()) background_.wait();
}

TrackStep TrackSession::Tracked(const EdgeTrackResult& result) {
  TrackStep step;
  step.state = TrackState::kTracking;
  step.pose = result.pose;
  step.quality = result.matched_fraction;
  step.residual_px = result.residual_px;
  step.contour = result.visible_edges;
  return step;
}

TrackState TrackSession::Untracked() const {
  return state_ == TrackState::kInitializing ? TrackState::kInitializing : TrackState::kLost;
}

absl::StatusOr<std::optional<TrackStep>> TrackSession::TryOnTrial(const cv::Mat& gray,
                                                                  const SE3& from,
                                                                  int frames_dropped,
                                                                  const StopRequested& stop) {
  absl::StatusOr<EdgeTrackResult> tracked =
      trial_.Track(gray, from, stop, ExtraLevels(frames_dropped));
  if (!tracked.ok()) return tracked.status();
  if (tracked->lost) return std::nullopt;
  TrackStep step = Tracked(*tracked);
  step.detected = true;
  return step;
}

TrackStep TrackSession::Detected(std::optional<TrackStep> tracked) const {
  if (tracked.has_value()) return *std::move(tracked);
  TrackStep none;
  none.state = Untracked();
  none.detected = true;
  return none;
}

absl::StatusOr<TrackStep> TrackSession::TrackDetected(const cv::Mat& gray,
                                                      const std::optional<SE3>& found,
                                                      const StopRequested& stop) {
  if (!found.has_value()) return Detected(std::nullopt);
  trial_.Reset();
  absl::StatusOr<std::optional<TrackStep>> tracked = TryOnTrial(gray, *found, 0, stop);
  if (!tracked.ok()) return tracked.status();
  return Detected(*std::move(tracked));
}

absl::StatusOr<std::optional<TrackStep>> TrackSession::DetectBeside(const cv::Mat& frame) {
  const StopRequested stop = [this] { return cancel_background_.load(); };
  absl::StatusOr<std::optional<SE3>> found = detector_(frame, stop);
  absl::StatusOr<std::optional<TrackStep>> step = std::nullopt;
  if (!found.ok()) {
    step = found.status();
  } else if (found->has_value()) {
    trial_.Reset();
    step = TryOnTrial(frame, **found, 0, stop);
  }
  // The frames kept since are tracked as they come, until none waits: the frame the session
  // takes the detection on then pays for one tracker step only. Frames that come faster than
  // they are tracked here (a flood on a busy core) would keep this going for ever: after
  // catch_up_frames of them, the ones still waiting are left to that frame.
  for (int tracked = 0;; ++tracked) {
    KeptFrame next;
    {
      std::lock_guard<std::mutex> lock(background_mu_);
      if (!step.ok() || !step->has_value() || pending_.empty() ||
          tracked >= options_.catch_up_frames) {
        background_finished_ = true;
        return step;
      }
      next = std::move(pending_.front());
      pending_.pop_front();
    }
    step = TryOnTrial(next.gray, (*step)->pose, next.frames_dropped, stop);
  }
}

void TrackSession::TakeDetection(TrackStep detected, TrackStep& step) {
  const bool tracking = step.state == TrackState::kTracking;
  if (detected.state != TrackState::kTracking ||
      (tracking ? detected.quality <= step.quality
                : detected.residual_px > options_.max_acquisition_residual_px)) {
    step.detected = true;
    return;
  }
  if (!tracking) confirmations_left_ = options_.confirm_frames;
  std::swap(tracker_, trial_);
  step = std::move(detected);
}

absl::StatusOr<TrackStep> TrackSession::Detect(const cv::Mat& gray, const StopRequested& stop) {
  frames_since_detection_ = 0;
  absl::StatusOr<std::optional<SE3>> found = detector_(gray, stop);
  if (!found.ok()) return found.status();
  return TrackDetected(gray, *found, stop);
}

int TrackSession::ExtraLevels(int frames_dropped) const {
  return frames_dropped > 0 ? options_.extra_levels_after_drop : 0;
}

absl::StatusOr<TrackStep> TrackSession::TrackFromLastPose(const cv::Mat& gray, int frames_dropped,
                                                          const StopRequested& stop) {
  TrackStep step;
  step.state = Untracked();
  if (!pose_.has_value()) return step;
  const bool started = state_ != TrackState::kTracking;
  const SE3 predicted = options_.constant_velocity && !started ? velocity_ * *pose_ : *pose_;
  if (started) tracker_.Reset();
  absl::StatusOr<EdgeTrackResult> tracked =
      tracker_.Track(gray, predicted, stop, ExtraLevels(frames_dropped));
  if (!tracked.ok()) return tracked.status();
  if (!tracked->lost) step = Tracked(*tracked);
  return step;
}

absl::StatusOr<TrackStep> TrackSession::Reacquire(const cv::Mat& gray, const StopRequested& stop) {
  TrackStep step;
  step.state = Untracked();
  if (!before_loss_.has_value()) return step;
  absl::StatusOr<EdgeTrackResult> tracked = tracker_.Track(gray, *before_loss_, stop);
  if (!tracked.ok()) return tracked.status();
  if (tracked->lost) return step;
  if (tracked->surface_patches < kMinSurfacePatches) {
    // Held by edges alone, the tracker has recorded what it sees as the object's new surface:
    // this recording is no test any more.
    before_loss_.reset();
    return step;
  }
  // Confirmed like a detection: the pose found again may be a few pixels off.
  confirmations_left_ = options_.confirm_frames;
  return Tracked(*tracked);
}

absl::StatusOr<TrackStep> TrackSession::StepWithDetection(const cv::Mat& gray, int frames_dropped,
                                                          const StopRequested& stop) {
  if (!pose_.has_value()) {
    absl::StatusOr<TrackStep> step = Reacquire(gray, stop);
    if (!step.ok() || step->state == TrackState::kTracking) return step;
    absl::StatusOr<TrackStep> detected = Detect(gray, stop);
    if (!detected.ok()) return detected.status();
    TakeDetection(*std::move(detected), *step);
    return step;
  }
  absl::StatusOr<TrackStep> step = TrackFromLastPose(gray, frames_dropped, stop);
  if (!step.ok() || step->state != TrackState::kTracking) return step;
  const bool confirming = confirmations_left_ > 0;
  if (confirming) --confirmations_left_;
  if (confirming || (options_.redetect_period_frames > 0 &&
                     frames_since_detection_ >= options_.redetect_period_frames)) {
    absl::StatusOr<TrackStep> redetected = Detect(gray, stop);
    if (!redetected.ok()) return redetected.status();
    TakeDetection(*std::move(redetected), *step);
  }
  return step;
}

absl::StatusOr<TrackStep> TrackSession::StepBesideDetection(const cv::Mat& gray,
                                                            int frames_dropped,
                                                            const StopRequested& stop) {
  absl::StatusOr<TrackStep> step =
      pose_.has_value() ? TrackFromLastPose(gray, frames_dropped, stop) : Reacquire(gray, stop);
  if (!step.ok()) return step;
  // Counts saturate: a stream can drop frames for ever while a detection runs on a busy core.
  constexpr int kMaxCounted = 1 << 30;
  const int not_kept =
      static_cast<int>(std::min<int64_t>(int64_t{not_kept_} + frames_dropped, kMaxCounted));
  bool ended = false;
  if (background_.valid()) {
    std::lock_guard<std::mutex> lock(background_mu_);
    ended = background_finished_;
    if (!ended && pending_.size() < static_cast<size_t>(std::max(0, options_.catch_up_frames))) {
      pending_.push_back({gray.clone(), not_kept});
      not_kept_ = 0;
    } else if (!ended) {
      not_kept_ = std::min(not_kept + 1, kMaxCounted);
    }
  }
  if (ended) {
    absl::StatusOr<std::optional<TrackStep>> detected = background_.get();
    std::deque<KeptFrame> waiting;
    waiting.swap(pending_);  // the detection has ended: nothing else reads them
    waiting.push_back({gray, not_kept});
    not_kept_ = 0;
    for (KeptFrame& frame : waiting) {
      if (!detected.ok() || !detected->has_value()) break;
      const SE3 from = (*detected)->pose;
      detected = TryOnTrial(frame.gray, from, frame.frames_dropped, stop);
    }
    if (!detected.ok()) return detected.status();
    TakeDetection(Detected(*std::move(detected)), *step);
  }
  const bool tracking = step->state == TrackState::kTracking;
  const bool periodic = options_.redetect_period_frames > 0 &&
                        frames_since_detection_ >= options_.redetect_period_frames;
  if (!background_.valid() && (!tracking || confirmations_left_ > 0 || periodic)) {
    if (tracking && confirmations_left_ > 0) --confirmations_left_;
    frames_since_detection_ = 0;
    background_finished_ = false;  // no detection runs: the launch below orders it before any
    background_ = std::async(std::launch::async,
                             [this, frame = gray.clone()] { return DetectBeside(frame); });
  }
  return step;
}

absl::StatusOr<TrackStep> TrackSession::Step(const cv::Mat& gray, const StopRequested& stop,
                                             int frames_dropped) {
  if (frames_dropped < 0 || options_.extra_levels_after_drop < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("frames dropped and extra levels after a drop must be >= 0, got ",
                     frames_dropped, " and ", options_.extra_levels_after_drop));
  }
  ++frames_since_detection_;
  absl::StatusOr<TrackStep> step = options_.background_detection
                                       ? StepBesideDetection(gray, frames_dropped, stop)
                                       : StepWithDetection(gray, frames_dropped, stop);
  if (!step.ok()) return step.status();
  if (step->state == TrackState::kTracking) {
    velocity_ = pose_.has_value() && state_ == TrackState::kTracking
                    ? step->pose * pose_->Inverse()
                    : SE3();
    pose_ = step->pose;
    before_loss_.reset();
  } else {
    if (state_ == TrackState::kTracking) before_loss_ = pose_;
    pose_.reset();  // a pose that does not hold (tracked or given) is no start: detect instead
  }
  state_ = step->state;
  return step;
}

}  // namespace vision
