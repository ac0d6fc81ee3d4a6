// Runs every planar pipeline on every suite, same images, one thread, and tallies the results per
// condition and overall.
#ifndef RECOGNITION_BENCH_PLANAR_RUNNER_H_
#define RECOGNITION_BENCH_PLANAR_RUNNER_H_

#include <array>
#include <filesystem>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "bench/planar_eval.h"

namespace bench {

struct PlanarBenchOptions {
  std::filesystem::path shared_data;  // holds 2d/box, 2d/oxford_boat, 2d/iguazu_noise
  std::filesystem::path opencv_data;  // Debian's opencv-doc examples/data
  // When non-empty, only these Oxford-layout folders run (10 px threshold), nothing else.
  std::vector<std::filesystem::path> datasets;
  bool quick = false;
  // Also runs ours with one choice changed at a time (homography estimator, descriptor, simulated
  // views) and the paper with our ratio test: the measurements behind the defaults.
  bool ablation = false;
  // When non-empty, only the suites of these names run (box, oxford_boat, iguazu_noise,
  // synthetic, graf, low_texture, lookalikes, catalogue_<size>); INVALID_ARGUMENT for a name
  // that is none of them.
  std::vector<std::string> suites;
};

// Thresholds, by data: synthetic truth is exact and the box reference agrees with other estimators
// to about 2.5 px; Oxford pair 1-6 ground truth sits ~6 px from every detector's estimate.
inline constexpr double kBoxThresholdPx = 5;
inline constexpr double kIguazuThresholdPx = 5;
inline constexpr double kOxfordThresholdPx = 10;

// Catalogue sizes of the scaling runs (synthetic catalogue plus distractors).
inline constexpr std::array kCatalogueSizes = {20, 200, 1000};
inline constexpr std::array kQuickCatalogueSizes = {6, 60};

struct ConditionResult {
  std::string name;
  std::string suite;
  double threshold_px = 0;
  bool catalogue_scaling = false;  // reported apart; not in `overall`
  int catalogue_size = 0;
  std::map<std::string, Tally> by_pipeline;
};

struct PlanarBenchResult {
  // Report order: ours, paper, the ablation ones, sift, sift_per_model.
  std::vector<std::string> pipelines;
  std::vector<ConditionResult> conditions;  // in the order they ran
  std::map<std::string, Tally> overall;     // every scene of every suite
  std::vector<std::string> suites_run;
  std::vector<std::string> notes;  // skipped data, models a pipeline could not learn
};

// Progress lines go to `progress` as scenes finish. Fails only if no suite could be loaded.
absl::StatusOr<PlanarBenchResult> RunPlanarBench(const PlanarBenchOptions& options,
                                                 std::ostream& progress, bool progress_is_tty);

}  // namespace bench

#endif  // RECOGNITION_BENCH_PLANAR_RUNNER_H_
