// recog-bench handeye: our Tsai-Lenz, Park-Martin and Daniilidis against every method of OpenCV's
// calibrateHandEye, on the same stations: the exact synthetic set, the real Franka eye-in-hand set
// against ViSP's published eMc, the eye-to-hand set for agreement, seeded noisy rigs (error against
// noise and against the number of stations) and the time for 24 stations.
#ifndef RECOGNITION_BENCH_HANDEYE_RUNNER_H_
#define RECOGNITION_BENCH_HANDEYE_RUNNER_H_

#include <filesystem>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace bench {

struct HandEyeBenchOptions {
  std::filesystem::path shared_data;  // holds calib/
  int noise_trials = 20;              // seeded rigs per noise level and station count
};

struct HandEyeFigures {
  double synthetic_rotation_error_deg = -1, synthetic_translation_error_m = -1;
  double real_rotation_error_deg = -1, real_translation_error_mm = -1;  // against ViSP's eMc
  // Eye-to-hand (no ground truth): distance from the median of all methods' answers.
  double eye_to_hand_rotation_deg = -1, eye_to_hand_translation_mm = -1;
  double ms = 0;  // one calibration of 24 noisy stations, median of repeats
};

// Mean errors over the trials of one noise level or station count.
struct HandEyeCurvePoint {
  double noise_rotation_deg = 0, noise_translation_mm = 0;
  int stations = 0;
  std::map<std::string, double> rotation_error_deg, translation_error_mm;  // per pipeline
};

struct HandEyeBenchResult {
  std::map<std::string, HandEyeFigures> pipelines;  // "ours_tsai", ..., "opencv_andreff"
  int real_stations = 0, real_skipped = 0, eye_to_hand_stations = 0;
  std::vector<HandEyeCurvePoint> noise_curve;    // 12 stations, noise growing
  std::vector<HandEyeCurvePoint> station_curve;  // 0.2 deg / 1 mm noise, stations growing
};

absl::StatusOr<HandEyeBenchResult> RunHandEyeBench(const HandEyeBenchOptions& options,
                                                   std::ostream& progress);
void PrintHandEyeTable(const HandEyeBenchResult& result, std::ostream& out);
std::string HandEyeJson(const HandEyeBenchResult& result, const std::string& command);

}  // namespace bench

#endif  // RECOGNITION_BENCH_HANDEYE_RUNNER_H_
