// The peer: OpenCV contrib's surface_matching (Drost's PPF as Tolga Birdal implemented it), run the
// way its sample modules/surface_matching/samples/ppf_load_match.cpp runs it.
#ifndef RECOGNITION_BENCH_PPF_OPENCV_PIPELINE_H_
#define RECOGNITION_BENCH_PPF_OPENCV_PIPELINE_H_

#include <memory>
#include <string>

#include "bench/ppf_pipeline.h"

namespace bench {

struct OpenCvPpfOptions {
  // PPF3DDetector(relativeSamplingStep, relativeDistanceStep): both 0.05 of the model diameter,
  // the values of its default constructor and our ddist. The sample trains at 0.025, but that
  // costs ~40x the training and ~100x the matching (24 s / 21 s on Mian rs1,
  // ../shared/data/README.md), beyond this bench's budget; --sweep runs 0.025 too.
  double sampling_step = 0.05;
  double distance_step = 0.05;
  // match(scene, results, 1.0 / 40.0, 0.05): the sample's values (every 40th sampled scene point
  // a reference point; scene sampled at 0.05 of the model diameter).
  double scene_sample_step = 1.0 / 40.0;
  double scene_distance = 0.05;
  // ICP(100, 0.005f, 2.5f, 8) on the first `icp_top` results: the sample's ICP and its N = 2 (two
  // are also what the two-instance score reads).
  int icp_top = 2;
  // Scenes without normals: computeNormalsPC3d(pc, pcn, 6, flip, viewpoint (0, 0, 0)). 6
  // neighbours as in the sample ppf_normal_computation.cpp; flipped toward the sensor at the
  // origin: unflipped, the eigenvector's sign is arbitrary and a pair feature's angles with it.
  int normal_neighbours = 6;
  bool flip_normals = true;
};

std::unique_ptr<PpfPipeline> MakeOpenCvPpfPipeline(std::string name,
                                                   const OpenCvPpfOptions& options = {});

}  // namespace bench

#endif  // RECOGNITION_BENCH_PPF_OPENCV_PIPELINE_H_
