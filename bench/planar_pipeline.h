// What the bench needs from a planar recogniser: learn a catalogue once, then say which catalogue
// objects a scene shows and where.
#ifndef RECOGNITION_BENCH_PLANAR_PIPELINE_H_
#define RECOGNITION_BENCH_PLANAR_PIPELINE_H_

#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

#include "absl/status/statusor.h"
#include "bench/planar_dataset.h"

namespace bench {

// One object hypothesis: present, or judged absent (then with a homography still).
struct Detection {
  int model = -1;          // index into the learned models
  cv::Matx33d homography;  // model pixels -> scene pixels
  int inliers = 0;
  // Of `inliers`, how many the pipeline found in an input-doubled octave (SIFT's octave -1); -1
  // when the pipeline does not say.
  int doubled_octave_inliers = -1;
  double score = NAN;      // the pipeline's confidence in [0, 1], NaN when it gives none
};

// Stage times as the pipeline reports them, milliseconds; the bench times the whole call itself.
struct StageTimes {
  double features_ms = 0;
  double match_ms = 0;
  double verify_ms = 0;
};

struct Recognition {
  std::vector<Detection> present;
  // Hypotheses with a homography that the pipeline judged absent, for score calibration.
  std::vector<Detection> rejected;
  StageTimes stages;
};

class PlanarPipeline {
 public:
  virtual ~PlanarPipeline() = default;
  virtual std::string_view name() const = 0;
  // Learns the catalogue (not timed). Returns one message per model it could not learn; such a
  // model can never be found, so its scenes count as misses.
  virtual std::vector<std::string> Learn(const std::vector<ModelImage>& models) = 0;
  virtual absl::StatusOr<Recognition> Recognize(const cv::Mat& gray) = 0;
};

}  // namespace bench

#endif  // RECOGNITION_BENCH_PLANAR_PIPELINE_H_
