// recog-bench track: 6D tracking accuracy and speed of our edge tracker (from the ground truth and
// from our recogniser's pose) against OpenCV contrib's rapid, on teabox-layout datasets and on
// rendered box sequences; see RunTrackBench.
#ifndef RECOGNITION_BENCH_TRACK_RUNNER_H_
#define RECOGNITION_BENCH_TRACK_RUNNER_H_

#include <cstdint>
#include <map>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace bench {

struct TrackBenchOptions {
  // Teabox-layout folders (color/, ground-truth/, Camera_L.xml, model/*.cao and *.init).
  std::vector<std::string> datasets;
  // Added to the datasets' principal point, pixels. Blender writes u0 = width / 2 (pixel corners
  // at integers); our pixel coordinates put the first pixel's centre at 0, hence -0.5 for renders.
  double principal_point_offset_px = -0.5;
  bool synthetic = true;  // also the rendered sequences (every TrackCondition)
  int synthetic_seed = 1;
  bool quick = false;     // fewer rendered frames
  // Every frame_step-th frame of each sequence goes to the trackers and the ones between are
  // dropped (a stream that falls behind its camera); ours is told how many, rapid is not. >= 1.
  int frame_step = 1;
  // TrackSessionOptions::extra_levels_after_drop for ours; nullopt: the session's default.
  std::optional<int> extra_levels_after_drop;
};

// Errors of one pipeline over one sequence (frames with ground truth).
struct TrackFigures {
  int frames = 0;
  int tracked = 0;  // frames the pipeline reports a pose for
  double rotation_error_deg_mean = 0, rotation_error_deg_max = 0;
  double translation_error_mm_mean = 0, translation_error_mm_max = 0;
  // Mean over the CAD vertices of the distance between their projections by the estimate and by
  // the ground truth.
  double corner_error_px_mean = 0, corner_error_px_max = 0;
  double ms_per_frame = 0;  // tracking frames only (no detection), one thread
  // The first frame's errors (-1 when it is not tracked): for ours_from_recognition, the
  // recogniser's pose refined by the tracker on that same frame, the stream's first answer.
  double first_rotation_error_deg = -1, first_translation_error_mm = -1;
  int detections = 0;       // frames the detector ran on
  std::vector<double> corner_error_px;  // per frame; infinite when not tracked
};

struct TrackSequenceResult {
  std::string name;
  std::map<std::string, TrackFigures> pipelines;  // "ours", "ours_from_recognition", "rapid"
  // full_occlusion only: frames from the box's reappearance until ours tracks it again within
  // 2 px (-1: never), and frames reported TRACKING while the box was hidden (must be 0).
  int recovery_frames = -1;
  int tracking_while_hidden = 0;
  // The recogniser's pose in the first frame from the homography alone, and that pose aligned to
  // the frame's edges by vision::AlignToEdges (EstimatePose's answer for an object with a CAD
  // model); negative when it finds nothing or the edges do not confirm it.
  double initial_rotation_error_deg = -1;
  double initial_translation_error_mm = -1;
  double aligned_rotation_error_deg = -1;
  double aligned_translation_error_mm = -1;
};

struct TrackBenchResult {
  std::vector<TrackSequenceResult> sequences;
};

absl::StatusOr<TrackBenchResult> RunTrackBench(const TrackBenchOptions& options,
                                               std::ostream& progress);

// TrackStream end to end through a loopback server over a temp SQLite store: the first dataset's
// face learned with its CAD model, its frames (raw GRAY8, played forwards then backwards so the
// motion stays continuous) from the frame-1 ground truth. Throughput and latency with frames paced
// at 240 fps (one stream) and 60 fps each (4 streams, in step and staggered); overload with frames
// flooded; losses (the object hidden now and then), with detections in the frames' turn and beside
// them.
struct LatencyMs {
  double p50 = 0, p99 = 0;
};

// One stream at 240 fps in which a textured occluder fills the frame for kLossFrames of every
// kLossPeriod frames (0.1 s of every 0.5 s): the tracker loses the box there and a detection must
// find it again.
inline constexpr int kLossPeriod = 120;
inline constexpr int kLossFrames = 24;
struct LossFigures {
  LatencyMs latency, server_latency;  // over every answer, as in StreamFigures
  int answers = 0;
  int tracked_while_hidden = 0;  // answers to hidden frames in state TRACKING (must be 0)
  // Per reappearance: sent frames from the first visible one to the first answered TRACKING
  // (-1 when one never recovered); their mean and max.
  double recovery_frames_mean = -1;
  int recovery_frames_max = -1;
};

struct StreamFigures {
  int frames_per_stream = 0;
  double fps_one_stream = 0;    // answers a second, one stream
  double fps_per_stream_4 = 0;  // the same, each of 4 concurrent streams (their mean)
  // Client-side, from sending a frame to receiving its answer, over answered frames: one stream;
  // 4 streams pooled, started together, so each stream's k-th frame arrives with the others'
  // (cameras on one trigger); and 4 staggered by a quarter of their frame period (free-running
  // cameras on four robots, whose frames interleave).
  LatencyMs latency, latency_4, latency_4_staggered;
  // The same runs' server-side latency (TrackResponse.latency_ms: from the frame's arrival to its
  // answer): the tracking and the admission gate, without the transport and the client.
  LatencyMs server_latency, server_latency_4, server_latency_4_staggered;
  int tracked_fraction_pct = 0;  // answers in state TRACKING, one paced stream
  // Flooded: answers (and how many of them TRACKING), server-side drops, and resident memory
  // growth over a first flood and over a second twice as long (flat memory: the second grows no
  // more than the first).
  int flood_answers = 0, flood_tracked = 0;
  uint64_t dropped_frames = 0;
  double rss_growth_first_flood_mb = 0;
  double rss_growth_mb = 0;
  // The first flood's server-side latency, and the same flood with each detection in its frame's
  // turn (TrackRequest.detection IN_FRAME): its answers, how many of them TRACKING, and their
  // server-side latency.
  LatencyMs flood_server_latency;
  int flood_in_frame_answers = 0, flood_in_frame_tracked = 0;
  LatencyMs flood_in_frame_server_latency;
  // Losses, each detection in its frame's turn and beside the tracking (the default).
  LossFigures losses_inline, losses_background;
};

absl::StatusOr<StreamFigures> RunStreamBench(const TrackBenchOptions& options,
                                             int frames_per_stream, std::ostream& progress);

// The machine-readable summary (issue 7's keys): the first dataset's pipelines, the full-occlusion
// recovery, every sequence under "sequences", and `stream` when given.
std::string TrackBenchJson(const TrackBenchResult& result, const StreamFigures* stream);

// `recog-bench stream`'s summary: {"suite": "stream", "stream": {...}}, the object TrackBenchJson
// writes under "stream".
std::string StreamBenchJson(const StreamFigures& stream);

}  // namespace bench

#endif  // RECOGNITION_BENCH_TRACK_RUNNER_H_
