// recog-bench em: Denzler et al.'s views models (vision/views/) on synthetic objects of 3D point
// features (bench/views_scenes.h): detector localisation, accuracy of the learned 3D features
// against the number of views, and classification and pose among 5 objects with 50 % background
// points; see RunEmBench.
#ifndef RECOGNITION_BENCH_EM_RUNNER_H_
#define RECOGNITION_BENCH_EM_RUNNER_H_

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace bench {

struct EmBenchOptions {
  bool quick = false;  // fewer objects, views and test images
  // Test seeds are seed, seed + 1, ...; the tuning seeds (the decision threshold) are 1000 + those.
  uint64_t seed = 1;
};

// Learned features against the truth: each true feature is matched to the nearest learned mean;
// it is found when that is within 5 % of the object size.
struct FeatureFigures {
  int views = 0;
  int objects = 0;
  double error_pct_size = 0;  // mean distance of found features to their truth, % of the size
  double error_pct_size_max = 0;
  int true_features = 0, found = 0;
  int learned_features = 0;  // spurious = learned - found
  double learn_s = 0;        // mean LearnViewsModel time per object
};

struct EmBenchResult {
  // Detector (point_features.h) on the renders: marks found within 3 px, their error.
  double detector_error_px_mean = 0, detector_error_px_rms = 0;
  double detector_recall = 0;
  double detector_extra_per_image = 0;  // detections not within 3 px of a mark
  // 15-feature objects, 40 views, from the detected points (the headline) and from the exact ones.
  FeatureFigures learn_detected;
  FeatureFigures learn_exact;
  std::vector<FeatureFigures> views_curve;  // exact points, 5 .. 50 views
  // Classification among 5 objects (15-30 features) learned from 40 rendered views each; test
  // images of each object and of background only, detected points.
  double decision_threshold = 0;  // the library's default (ViewsMatchOptions)
  double tuned_threshold = 0;     // the best on the tuning seeds (the default was chosen so)
  // Tuning images: the best score of any model on each background-only image, and the true
  // model's score on each image of an object: how far apart the two populations lie.
  std::vector<double> tuning_absent_scores, tuning_present_scores;
  int present_images = 0, absent_images = 0;
  double classification_accuracy = 0;  // all test images: right object present, or none
  double present_accuracy = 0, absent_accuracy = 0;
  double pose_error_deg = 0, pose_error_deg_max = 0;  // correctly classified images
  double translation_error_pct_size = 0;
  double classify_ms = 0;  // ClassifyViews over the 5 models, per image, detection excluded
  double detect_ms = 0;
  double tuning_accuracy = 0;
};

absl::StatusOr<EmBenchResult> RunEmBench(const EmBenchOptions& options, std::ostream& progress);

void PrintEmTable(const EmBenchResult& result, std::ostream& out);

// {"suite": "em", "feature_error_pct_size", "classification_accuracy", "pose_error_deg",
// "learn_s", "classify_ms"} plus the detail under other keys.
std::string EmJson(const EmBenchResult& result, const std::string& command);

}  // namespace bench

#endif  // RECOGNITION_BENCH_EM_RUNNER_H_
