// The peer: what find_object_2d users typically run. OpenCV SIFT, FLANN KD-tree matching with
// Lowe's ratio test, findHomography with RANSAC, and "present" when RANSAC keeps enough inliers.
#ifndef RECOGNITION_BENCH_SIFT_PIPELINE_H_
#define RECOGNITION_BENCH_SIFT_PIPELINE_H_

#include <memory>

#include "bench/planar_pipeline.h"

namespace bench {

struct SiftPeerOptions {
  float ratio = 0.75f;             // Lowe's nearest / second-nearest distance ratio
  double ransac_threshold_px = 3;  // OpenCV's findHomography default
  int min_inliers = 10;            // find_object's Homography/minimumInliers default
  int kd_trees = 4;                // FLANN KDTreeIndexParams default (and find_object's)
  int checks = 32;                 // FLANN SearchParams default (and find_object's)
};

std::unique_ptr<PlanarPipeline> MakeSiftPipeline(const SiftPeerOptions& options = {});

}  // namespace bench

#endif  // RECOGNITION_BENCH_SIFT_PIPELINE_H_
