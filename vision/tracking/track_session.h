// One object followed through one camera stream: the edge tracker frame to frame, a detector for
// the first pose and after loss, and the state a robot acts on (initialising, tracking, lost).
#ifndef RECOGNITION_VISION_TRACKING_TRACK_SESSION_H_
#define RECOGNITION_VISION_TRACKING_TRACK_SESSION_H_

#include <atomic>
#include <deque>
#include <functional>
#include <future>
#include <mutex>
#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "vision/geometry/se3.h"
#include "vision/stop.h"
#include "vision/tracking/edge_tracker.h"

namespace vision {

enum class TrackState {
  kInitializing,  // no pose yet: waiting for the detector (or for the given pose to hold)
  kTracking,      // the pose is this frame's
  kLost,          // the object was tracked and is not any more: re-detecting
};

// Finds the object in a frame from scratch (recognition): its pose, or nullopt when it is not in
// view. Errors abort the step.
using PoseDetector =
    std::function<absl::StatusOr<std::optional<SE3>>(const cv::Mat& gray, const StopRequested&)>;

struct TrackSessionOptions {
  // While tracking, the detector also runs every this many frames (0: only when not tracking) and
  // its pose replaces the tracked one when the tracker, started there, matches more of the model:
  // a drift the tracker cannot see by itself.
  int redetect_period_frames = 0;
  // After a detection starts tracking (the first pose, or after a loss), the detector runs again
  // on each of this many following frames, its pose taken on the same rule: an object that comes
  // back into view is first found while still partly hidden, at a poor pose the tracker would
  // otherwise keep (docs/results.md, full occlusion).
  int confirm_frames = 4;
  // A detection that would start tracking (not one replacing a tracked pose) is taken only when
  // the tracker fits it within this robust RMS edge residual, pixels. A detection of an object
  // still partly hidden can be far off and yet match enough edges (the occluder's) to be tracked
  // on its own frame. 1 chosen on the tuning seeds 2 to 5 (docs/results.md): of the detections
  // that started tracking, 35 of the 45 more than 5 px off are above it, 2 of the 325 within 2 px.
  double max_acquisition_residual_px = 1.0;
  // Predict each frame's pose from the last two (constant velocity) instead of the last one.
  bool constant_velocity = false;
  // A frame after dropped ones (Step's `frames_dropped`) is tracked from this many coarser
  // pyramid levels more (EdgeTracker::Track's `extra_levels`; each doubles the reach): the object
  // moved two or more frames' worth since the last one. 0: not. 1 chosen on the tuning seeds 2
  // to 5 with every other frame dropped (docs/results.md).
  int extra_levels_after_drop = 1;
  // Run the detector beside the tracking, on a copy of the frame it starts on, instead of inside
  // Step. Step then never waits for it: while it runs, frames are answered at the tracker's speed
  // (tracked from the last pose, or not tracked), and its pose is carried by the tracker, on the
  // detection's thread, from its frame through the frames since as they come (the object moved
  // meanwhile, or left); the first Step after that takes it, one tracker step from its own frame.
  // A live camera's choice: a detection costs tens of frames of the tracker's time. Off, each
  // frame waits for its own detection, as a recorded sequence needs (every frame answered for
  // itself; deterministic).
  bool background_detection = false;
  // background_detection: at most this many frames kept waiting for the detection to carry its
  // pose through (copies of the stream's frames; later ones are not kept, and the pose jumps from
  // the last one kept to the next), and at most this many tracked on its thread once it ends (the
  // frame that takes it tracks any still waiting). 16 frames is 67 ms at 240 fps and 0.5 s at 30,
  // longer than a detection takes; a tracker step takes a tenth of a 240 fps frame's time.
  int catch_up_frames = 16;
};

struct TrackStep {
  TrackState state = TrackState::kInitializing;
  SE3 pose;                   // camera from object; meaningful when state == kTracking
  double quality = 0;         // fraction of the model's control points matched (0 when not tracked)
  double residual_px = 0;     // robust RMS edge distance of the matched points
  // A detection was used this frame: it ran on this frame, or (background_detection) it ended
  // since the last Step.
  bool detected = false;
  std::vector<ImageSegment> contour;  // the model's visible edges at `pose` (tracking only)
};

class TrackSession {
 public:
  // `initial`: a pose to start from (the first frame refines it), or nullopt to detect it.
  TrackSession(EdgeTracker tracker, PoseDetector detector, std::optional<SE3> initial,
               TrackSessionOptions options = {});
  // Cancels a background detection and waits for it.
  ~TrackSession();

  TrackSession(const TrackSession&) = delete;
  TrackSession& operator=(const TrackSession&) = delete;

  // Processes the next frame (CV_8UC1, the tracker camera's size); `frames_dropped` (>= 0) of
  // the stream came between the last Step's frame and this one and were not given to the session.
  // Errors of the tracker or the detector (a wrong frame size, CANCELLED) leave the session as it
  // was; a background detection's error is returned by the Step after it ends.
  absl::StatusOr<TrackStep> Step(const cv::Mat& gray, const StopRequested& stop = {},
                                 int frames_dropped = 0);

  TrackState state() const { return state_; }
  const EdgeTracker& tracker() const { return tracker_; }

 private:
  // The frame's step with the detector run inside it, or beside the tracking.
  // `frames_dropped` as Step's.
  absl::StatusOr<TrackStep> StepWithDetection(const cv::Mat& gray, int frames_dropped,
                                              const StopRequested& stop);
  absl::StatusOr<TrackStep> StepBesideDetection(const cv::Mat& gray, int frames_dropped,
                                                const StopRequested& stop);
  // EdgeTracker::Track's `extra_levels` for a frame `frames_dropped` after the last one tracked.
  int ExtraLevels(int frames_dropped) const;
  // Tracks `gray` from the last pose (the state when it fails or there is none).
  absl::StatusOr<TrackStep> TrackFromLastPose(const cv::Mat& gray, int frames_dropped,
                                              const StopRequested& stop);
  // While lost: tracks `gray` from the pose held before the loss, with the surface recorded
  // before it, taken only when that surface is seen again (an object the occluder uncovers
  // where it was).
  absl::StatusOr<TrackStep> Reacquire(const cv::Mat& gray, const StopRequested& stop);
  // A detection is tried on `trial_` (below), and taken, or not, by TakeDetection. The three
  // ways to try one:
  // detects in `gray`, then tracks from the detected pose;
  absl::StatusOr<TrackStep> Detect(const cv::Mat& gray, const StopRequested& stop);
  // tracks `gray` from a detection's answer `found` (a detection the tracker does not confirm
  // counts as none);
  absl::StatusOr<TrackStep> TrackDetected(const cv::Mat& gray, const std::optional<SE3>& found,
                                          const StopRequested& stop);
  // (background_detection, on the detection's own thread) detects in `frame`, tracks from the
  // detected pose, then through the frames kept since (pending_) as they come, until none waits
  // or catch_up_frames of them are tracked: the last of them tracked, or nullopt when nothing
  // was found or it was lost on the way.
  absl::StatusOr<std::optional<TrackStep>> DetectBeside(const cv::Mat& frame);
  // Tracks `gray` on trial_ from `from`, `frames_dropped` after the frame `from` was found on: its
  // step (detected), or nullopt when lost.
  absl::StatusOr<std::optional<TrackStep>> TryOnTrial(const cv::Mat& gray, const SE3& from,
                                                      int frames_dropped,
                                                      const StopRequested& stop);
  // A tried detection's step: `tracked`, or a step that is not tracked and notes the detection.
  TrackStep Detected(std::optional<TrackStep> tracked) const;
  // The one rule for a tried detection `detected` (its step, from one of the three above): it
  // replaces `step` when it tracks and `step` does not (and its fit is within
  // max_acquisition_residual_px), or when it matches more of the model; its tracker then becomes
  // the session's, and one that starts tracking is confirmed on the next frames. Otherwise `step`
  // only notes that a detection was used.
  void TakeDetection(TrackStep detected, TrackStep& step);
  // The state of a frame that is not tracked.
  TrackState Untracked() const;
  static TrackStep Tracked(const EdgeTrackResult& result);

  EdgeTracker tracker_;
  // A second tracker on which detections are tried: one that is not adopted leaves tracker_'s
  // polarities and surface recording as they were (forgetting the recording would let the next
  // frame, an occluder perhaps, be recorded as the object's surface).
  EdgeTracker trial_;
  PoseDetector detector_;
  TrackSessionOptions options_;
  TrackState state_ = TrackState::kInitializing;
  std::optional<SE3> pose_;      // the last tracked (or the given initial) pose
  std::optional<SE3> before_loss_;  // the last pose tracked before a loss, while lost
  SE3 velocity_;                 // pose_ = velocity_ * previous pose
  int frames_since_detection_ = 0;
  int confirmations_left_ = 0;   // frames on which the detector runs again (confirm_frames)
  // background_detection: the detection running, if valid (it owns trial_ until it ends); the
  // frames since, waiting for it to track them (at most catch_up_frames, each with the frames not
  // kept before it: dropped before the session, or beyond catch_up_frames); whether it has ended
  // (then it takes no more frames); the frames not kept since the last kept one; its cancellation.
  struct KeptFrame {
    cv::Mat gray;
    int frames_dropped = 0;
  };
  std::future<absl::StatusOr<std::optional<TrackStep>>> background_;
  std::mutex background_mu_;
  std::deque<KeptFrame> pending_;     // guarded by background_mu_
  bool background_finished_ = false;  // guarded by background_mu_
  int not_kept_ = 0;
  std::atomic<bool> cancel_background_{false};
};

}  // namespace vision

#endif  // RECOGNITION_VISION_TRACKING_TRACK_SESSION_H_
