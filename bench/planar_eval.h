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
// - mean corner error: mean distance of the model image's 4 corners mapped by the estimate and by
//   the truth, scene pixels, averaged over recognised objects only.
// - ms per image: wall clock of the recognition call (features + match + verify; learning excluded).
//   Its process CPU time is kept too.
#ifndef RECOGNITION_BENCH_PLANAR_EVAL_H_
#define RECOGNITION_BENCH_PLANAR_EVAL_H_

#include <vector>

#include <opencv2/core/matx.hpp>
#include <opencv2/core/types.hpp>

#include "bench/planar_dataset.h"
#include "bench/planar_pipeline.h"

namespace bench {

struct Tally {
  int scenes = 0;
  int objects = 0;           // (scene, shown object) pairs
  int recognised = 0;
  int wrong_pose = 0;        // shown object reported present, but no instance within the threshold
  double corner_error_sum = 0;  // over recognised objects
  long absent_decisions = 0;    // (scene, catalogue object not shown) pairs
  int false_positives = 0;
  int scenes_with_absent = 0;   // scenes where some catalogue object is not shown
  int scenes_with_false_positive = 0;
  int extra_instances = 0;      // present instances of a shown object beyond the best one
  double ms_sum = 0;
  double cpu_ms_sum = 0;  // process CPU time: on a shared machine it moves less than wall clock
  StageTimes stage_sum;

  void Add(const Tally& other);

  double recognition_rate() const;
  double false_positive_rate() const;
  double scene_false_positive_rate() const;
  double mean_corner_error_px() const;  // NaN when nothing was recognised
  double ms_per_image() const;
  double cpu_ms_per_image() const;
};

// Mean distance between the model's corners mapped by `estimate` and by `truth`.
double MeanCornerError(const cv::Matx33d& estimate, const cv::Matx33d& truth, cv::Size model);

// Scores one pipeline's answer on one scene. `catalogue` gives every model's image size.
Tally ScoreScene(const Scene& scene, const Recognition& recognition, double ms, double cpu_ms,
                 const std::vector<cv::Size>& catalogue, double threshold_px);

}  // namespace bench

#endif  // RECOGNITION_BENCH_PLANAR_EVAL_H_
