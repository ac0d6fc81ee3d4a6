// recog-bench snake: the attention module and contour tracker of Denzler et al. (section 4):
// contour IoU against the exact masks of a synthetic moving blob, speed at the paper's 128x128, and
// speed and what is found on static-camera videos without ground truth; see RunSnakeBench.
#ifndef RECOGNITION_BENCH_SNAKE_RUNNER_H_
#define RECOGNITION_BENCH_SNAKE_RUNNER_H_

#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace bench {

// The seed the tracker's defaults were tuned on; reports use another (SnakeBenchOptions::seed).
inline constexpr int kSnakeTuningSeed = 2;

struct SnakeBenchOptions {
  int seed = 1;        // of the synthetic sequence
  bool quick = false;  // one timing repeat, the first 100 frames of each video
  // Videos without ground truth; a missing file is skipped with a message.
  std::vector<std::string> videos;
  std::string picture;  // PNG to write: 4 tracked frames of each video with the contour drawn
};

// One tracker configuration over the synthetic sequence (640x480 frames, blob radius 80 px).
struct SnakeSyntheticFigures {
  int frames = 0;
  // Per frame, the IoU of the tracker's contour with the exact mask; 0 when it reports none. Frame
  // 0 has no previous frame for attention and is left out of the mean.
  std::vector<double> iou;
  double iou_mean = 0;      // frames 1..n-1
  double iou_tracked_mean = 0;  // over frames reported tracking
  int tracked = 0, acquisitions = 0, losses = 0;
  double ms_per_frame = 0;        // 640x480 frames (resampling to 128x128 included)
  double ms_per_frame_128 = 0;    // the same frames given at 128x128: the speed target's figure
  double mean_snake_iterations = 0;
};

// A video without ground truth: speed and what the tracker finds.
struct SnakeVideoFigures {
  std::string name;  // file name
  int frames = 0, width = 0, height = 0;
  double ms_per_frame = 0;
  int searching = 0, tracking = 0, lost = 0;  // frames in each state
  int acquisitions = 0;                       // searching or lost, then tracking
  double mean_regions = 0;       // connected moving regions, over frames attention ran on
  double mean_contour_points = 0, mean_box_fraction = 0;  // tracking frames; box / image area
};

struct SnakeBenchResult {
  int seed = 1;
  std::map<std::string, SnakeSyntheticFigures> synthetic;  // "greedy" (the default), "kass"
  std::vector<SnakeVideoFigures> videos;
  std::vector<std::string> skipped;  // videos not found
  std::string picture;               // written, or empty
};

// Runs the suite, printing progress. Errors: the synthetic sequence cannot be rendered, a video
// cannot be decoded, the picture cannot be written.
absl::StatusOr<SnakeBenchResult> RunSnakeBench(const SnakeBenchOptions& options,
                                               std::ostream& progress);

void PrintSnakeTable(const SnakeBenchResult& result, std::ostream& out);

// {"suite": "snake", "iou_mean", "ms_per_frame"} (the default tracker on the synthetic sequence,
// ms at 128x128) plus the detail under "synthetic", "videos" and the run's "command" and seeds.
std::string SnakeJson(const SnakeBenchResult& result, const std::string& command);

}  // namespace bench

#endif  // RECOGNITION_BENCH_SNAKE_RUNNER_H_
