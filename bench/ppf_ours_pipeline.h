// Our recogniser (vision/shape/ppf_matcher.h) behind the bench's PpfPipeline interface.
#ifndef RECOGNITION_BENCH_PPF_OURS_PIPELINE_H_
#define RECOGNITION_BENCH_PPF_OURS_PIPELINE_H_

#include <memory>
#include <string>

#include "bench/ppf_pipeline.h"

namespace bench {

// Sweepable options of ours; everything else stays at the library's defaults.
struct OursPpfOptions {
  double sampling_distance = 0.05;        // PpfOptions::sampling_distance (ddist)
  double scene_sampling_distance = 0.05;  // PpfMatchOptions::scene_sampling_distance
  int reference_stride = 5;               // PpfMatchOptions::reference_stride (srp)
  bool remove_background_planes = true;   // PpfMatchOptions::remove_background_planes
  int prescored_clusters = 128;           // PpfMatchOptions::prescored_clusters
  double close_occlusion_penalty = 1;     // PpfMatchOptions::close_occlusion_penalty
  // Search the set's other objects too and drop the target's detections they explain
  // (vision::SuppressExplained), as the service's Recognize does over its whole catalogue.
  bool whole_catalogue = false;
};

// The defaults above must equal the library's (checked in the .cc). One thread.
std::unique_ptr<PpfPipeline> MakeOursPpfPipeline(std::string name,
                                                 const OursPpfOptions& options = {});

}  // namespace bench

#endif  // RECOGNITION_BENCH_PPF_OURS_PIPELINE_H_
