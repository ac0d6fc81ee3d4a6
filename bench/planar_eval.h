// Scoring planar detections against ground truth.
//
// Definitions (docs/results.md repeats them):
// - recognised: the scene shows the object and the pipeline reports it present with some instance
//   whose mean corner error is below the suite's threshold.
// - recognition rate = recognised / objects shown, over all (scene, shown object) pairs.
// - false positive: a catalogue object NOT shown in the scene reported present at all.
//   false-positive rate = false positives / (scene, absent catalogue object) decisions, so a
//   no-object scene against a 20-object catalogue makes 20 decisions. The per-scene rate (scenes
//   with any false positive / scenes with an absent object) is reported too.
//   Also reported: the rate counting only false positives with a plausible outline (see Tally).
// - mean corner error: mean distance of the model image's 4 corners mapped by the estimate and by
//   the truth, scene pixels, averaged over recognised objects only.
// - ms per image: wall clock of the recognition call (features + match + verify; learning
// excluded).
//   Its process CPU time is kept too.
#ifndef RECOGNITION_BENCH_PLANAR_EVAL_H_
#define RECOGNITION_BENCH_PLANAR_EVAL_H_

#include <array>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core/matx.hpp>
#include <opencv2/core/types.hpp>

#include "bench/planar_dataset.h"
#include "bench/planar_pipeline.h"

namespace bench {

// Reliability of a pipeline's score: its hypotheses (present or judged absent) binned by score,
// with how many in each bin were right (a shown object, within the suite's corner threshold).
struct ScoreCalibration {
  static constexpr int kBins = 10;  // [0, 0.1), ..., [0.9, 1]
  std::array<int, kBins> count{};
  std::array<int, kBins> correct{};
  std::array<double, kBins> score_sum{};

  void Add(double score, bool right);
  void Add(const ScoreCalibration& other);
  int total() const;
  // Precision (fraction right) of bin b; NaN when empty.
  double precision(int b) const;
  // Expected calibration error: sum over bins of n_b / n |precision_b - mean score_b|; NaN when
  // empty.
  double expected_calibration_error() const;
};

struct Tally {
  int scenes = 0;
  int objects = 0;  // (scene, shown object) pairs
  int recognised = 0;
  int wrong_pose = 0;  // shown object reported present, but no instance within the threshold
  double corner_error_sum = 0;  // over recognised objects
  // Per shown object, in the order scored: its mean corner error if recognised, else NaN. Every
  // pipeline scores the same scenes in the same order, so two pipelines' lists align.
  std::vector<double> corner_errors;
  long absent_decisions = 0;    // (scene, catalogue object not shown) pairs
  int false_positives = 0;
  // False positives whose outline is a convex quadrilateral of at least kMinOutlineArea: a naive
  // inlier-count rule also "finds" homographies that collapse the model to a point, which no user
  // would take for a detection; this count separates the two.
  int plausible_false_positives = 0;
  int scenes_with_absent = 0;  // scenes where some catalogue object is not shown
  int scenes_with_false_positive = 0;
  int extra_instances = 0;  // present instances of a shown object beyond the best one
  double ms_sum = 0;
  double cpu_ms_sum = 0;  // process CPU time: on a shared machine it moves less than wall clock
  StageTimes stage_sum;
  // By model name, for diagnosis: which objects are missed, which are imagined.
  std::map<std::string, int> misses_by_model;
  std::map<std::string, int> false_positives_by_model;
  // Shown objects and recognised ones by the model's split (kTuningSplit, kTestSplit).
  std::map<std::string, int> objects_by_split;
  std::map<std::string, int> recognised_by_split;
  std::map<std::string, double> corner_error_sum_by_split;
  // Over recognised objects whose best detection says how many of its inliers come from an
  // input-doubled octave: their inliers, and those.
  long reporting_inliers = 0;
  long doubled_octave_inliers = 0;
  ScoreCalibration calibration;

  void Add(const Tally& other);

  double recognition_rate() const;
  double recognition_rate(std::string_view split) const;
  double false_positive_rate() const;
  double plausible_false_positive_rate() const;
  double scene_false_positive_rate() const;
  double mean_corner_error_px() const;  // NaN when nothing was recognised
  double mean_corner_error_px(std::string_view split) const;
  // doubled_octave_inliers / reporting_inliers; NaN when no detection reported them.
  double doubled_octave_inlier_share() const;
  double ms_per_image() const;
  double cpu_ms_per_image() const;
};

inline constexpr double kMinOutlineArea = 100;  // scene pixels^2

// Whether `h` maps the model's corners to a convex quadrilateral of at least kMinOutlineArea.
bool PlausibleOutline(const cv::Matx33d& h, cv::Size model);

// Mean distance between the model's corners mapped by `estimate` and by `truth`.
double MeanCornerError(const cv::Matx33d& estimate, const cv::Matx33d& truth, cv::Size model);

// Mean corner error of `t` and of `other` over the objects both recognised (their corner_errors
// align), and how many: the like-for-like comparison, since each pipeline's own mean is over the
// objects it found. {NaN, NaN, 0} when there are none or the lists do not align.
struct CommonCornerError {
  double error_px = NAN;
  double other_error_px = NAN;
  int objects = 0;
};
CommonCornerError CornerErrorOverCommonObjects(const Tally& t, const Tally& other);

// Scores one pipeline's answer on one of `suite`'s scenes.
Tally ScoreScene(const Suite& suite, const Scene& scene, const Recognition& recognition, double ms,
                 double cpu_ms);

}  // namespace bench

#endif  // RECOGNITION_BENCH_PLANAR_EVAL_H_
