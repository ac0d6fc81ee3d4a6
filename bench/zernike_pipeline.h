// Our recogniser (vision/planar/planar_recognizer.h) behind the bench's pipeline interface, run with given
// options: the defaults ("ours") or vision::PaperOptions() ("paper").
#ifndef RECOGNITION_BENCH_ZERNIKE_PIPELINE_H_
#define RECOGNITION_BENCH_ZERNIKE_PIPELINE_H_

#include <memory>
#include <string>

#include "bench/planar_pipeline.h"
#include "vision/planar/planar_recognizer.h"

namespace bench {

std::unique_ptr<PlanarPipeline> MakeZernikePipeline(std::string name,
                                                    vision::PlanarOptions options);

}  // namespace bench

#endif  // RECOGNITION_BENCH_ZERNIKE_PIPELINE_H_
