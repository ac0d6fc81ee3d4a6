// One object followed through one camera stream: the edge tracker frame to frame, a detector for
// the first pose and after loss, and the state a robot acts on (initialising, tracking, lost).
#ifndef RECOGNITION_VISION_TRACKING_TRACK_SESSION_H_
#define RECOGNITION_VISION_TRACKING_TRACK_SESSION_H_

#include <functional>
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
  // Predict each frame's pose from the last two (constant velocity) instead of the last one.
  bool constant_velocity = false;
};

struct TrackStep {
  TrackState state = TrackState::kInitializing;
  SE3 pose;                   // camera from object; meaningful when state == kTracking
  double quality = 0;         // fraction of the model's control points matched (0 when not tracked)
  double residual_px = 0;     // robust RMS edge distance of the matched points
  bool detected = false;      // the detector ran this frame
  std::vector<ImageSegment> contour;  // the model's visible edges at `pose` (tracking only)
};

class TrackSession {
 public:
  // `initial`: a pose to start from (the first frame refines it), or nullopt to detect it.
  TrackSession(EdgeTracker tracker, PoseDetector detector, std::optional<SE3> initial,
               TrackSessionOptions options = {});

  // Processes the next frame (CV_8UC1, the tracker camera's size). Errors of the tracker or the
  // detector (a wrong frame size, CANCELLED) leave the session as it was.
  absl::StatusOr<TrackStep> Step(const cv::Mat& gray, const StopRequested& stop = {});

  TrackState state() const { return state_; }
  const EdgeTracker& tracker() const { return tracker_; }

 private:
  // Detects, then tracks from the detected pose; a detection the tracker does not confirm counts
  // as none.
  absl::StatusOr<TrackStep> Detect(const cv::Mat& gray, const StopRequested& stop);
  static TrackStep Tracked(const EdgeTrackResult& result);

  EdgeTracker tracker_;
  PoseDetector detector_;
  TrackSessionOptions options_;
  TrackState state_ = TrackState::kInitializing;
  std::optional<SE3> pose_;      // the last tracked (or the given initial) pose
  SE3 velocity_;                 // pose_ = velocity_ * previous pose
  int frames_since_detection_ = 0;
  int confirmations_left_ = 0;   // frames on which the detector runs again (confirm_frames)
};

}  // namespace vision

#endif  // RECOGNITION_VISION_TRACKING_TRACK_SESSION_H_
