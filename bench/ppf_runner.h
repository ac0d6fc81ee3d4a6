// `recog-bench ppf`: our shape recogniser and OpenCV's PPF3DDetector on the same 3D scenes, one
// thread each: synthetic Primitives and Household sets (bench/ppf_scenes.h), Mian rs1, the
// Stanford Retrieval scenes and object-absent real scenes (bench/ppf_datasets.h); tallies per set
// and overall (bench/ppf_eval.h), a table for people and JSON for machines.
#ifndef RECOGNITION_BENCH_PPF_RUNNER_H_
#define RECOGNITION_BENCH_PPF_RUNNER_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "bench/ppf_eval.h"

namespace bench {

// What --pipeline may name (MainPipelines builds each).
inline constexpr std::string_view kPpfPipelineNames[] = {
    "ours",           "opencv",        "opencv-sample", "pcl",
    "ours-by-votes",  "ours-catalogue", "ours-with-planes", "ours-without-close-occlusion"};

struct PpfBenchOptions {
  std::filesystem::path shared_data;          // holds 3d/
  std::filesystem::path opencv_surface_data;  // opencv-doc examples/surface_matching/data
  bool quick = false;   // a few scenes of every set, Mian parasaurolophus on the 12k rs1
  bool tuning = false;  // synthetic tuning seeds instead of the test seeds
  bool sweep = false;   // also ddist x scene sampling for both pipelines, see RunPpfBench
  // Scenes without the target per target object (not with quick): more evidence on false
  // positives, within each seed range's reserve (kMaxAbsentScenes).
  int absent_scenes = 5;
  std::vector<std::string> pipelines = {"ours", "opencv"};  // which of them run
  // Single-case mode (all three set): only this Mian-format case runs.
  std::filesystem::path model, scene, gt;
  double metres_per_unit = 0.001;
};

// Synthetic set sizes per target object: scenes with one instance, with two, without the target.
inline constexpr int kScenesPerCount = 10;
inline constexpr int kMaxAbsentScenes = 30;  // 2 x 10 + 30 seeds: the 50 each range reserves
inline constexpr int kQuickScenesPerCount = 1;
inline constexpr int kQuickAbsentScenes = 1;
// Noise as a fraction of the target's diameter, the seed's figures.
inline constexpr double kHouseholdNoise = 0.007;
inline constexpr double kPrimitivesNoise = 0.015;

struct PpfSetResult {
  std::string name;
  std::map<std::string, PpfTally> by_pipeline;
  // object -> pipeline -> tally, for the per-object table (the seed's Figure 3).
  std::map<std::string, std::map<std::string, PpfTally>> by_object;
  double seconds = 0;
};

struct PpfLearnStats {
  int models = 0;
  double seconds = 0;
  int with_bytes = 0;
  double bytes = 0;
  std::vector<std::string> failures;
};

struct PpfCaseRecord {
  std::string pipeline, set, object, scene;
  CaseScore score;
  double diameter = 0;
  double ms = 0;
};

struct PpfSweepPoint {
  std::string pipeline;
  double ddist = 0;
  std::string scene_parameter;  // "srp" (ours) or "relative_scene_sample_step" (opencv)
  double scene_value = 0;
  PpfTally tally;
  double learn_s = 0;
};

struct PpfBenchResult {
  std::vector<std::string> pipelines;  // ours (when built with it), opencv
  std::map<std::string, bool> decisive;
  std::vector<PpfSetResult> sets;
  std::map<std::string, PpfTally> overall;
  std::map<std::string, PpfLearnStats> learn;
  std::vector<PpfCaseRecord> cases;  // single-case mode only
  std::vector<PpfSweepPoint> sweep;
  std::string seeds;  // which synthetic seeds ran
  std::vector<std::string> notes;
  bool single_case = false;
  double seconds = 0;
};

// Progress lines (one per set, one per sweep point) go to `progress`. --sweep runs, besides the
// main run, ours over ddist {0.025, 0.04, 0.05, 0.07} x srp {2, 5, 10} and OpenCV over the same
// ddist x relativeSceneSampleStep {1/5, 1/10, 1/40}, on Mian rs1 (the 12k decimation, or
// 0.025 alone costs OpenCV minutes per case) and the tuning seeds of two objects per synthetic set.
absl::StatusOr<PpfBenchResult> RunPpfBench(const PpfBenchOptions& options, std::ostream& progress);

void PrintPpfTable(const PpfBenchResult& result, std::ostream& out);

// {"suite": "ppf", "pipelines": {"ours": {...}, "opencv": {...}}, ...}; the keys of every
// pipeline's metrics are a contract.
std::string PpfJson(const PpfBenchResult& result, const std::string& command, bool quick);

}  // namespace bench

#endif  // RECOGNITION_BENCH_PPF_RUNNER_H_
