// The peer: find_object_2d with SIFT, as its users run it. OpenCV SIFT, FLANN KD-tree matching with
// a nearest-neighbour distance ratio test, findHomography with RANSAC, and "present" when RANSAC
// keeps enough inliers. Two matching modes: find_object's default (one index over the catalogue,
// queried by the scene) and the per-model one (the scene indexed, each model queried against it).
#ifndef RECOGNITION_BENCH_SIFT_PIPELINE_H_
#define RECOGNITION_BENCH_SIFT_PIPELINE_H_

#include <memory>
#include <string>

#include "bench/planar_pipeline.h"

namespace bench {

// How the nearest (d1) and second-nearest (d2) distances are compared.
enum class RatioTest {
  // d1^2 <= ratio * d2^2: find_object compares cv::flann::Index's raw L2 output, which is the
  // squared distance, so its 0.8 is a distance ratio of sqrt(0.8) = 0.89.
  kSquaredAtMost,
  // d1 < ratio * d2 on cv::DMatch distances (Euclidean): OpenCV's feature_homography tutorial.
  kDistanceBelow,
};

// The defaults are find_object's (include/find_object/Settings.h): the pipeline named "sift".
struct SiftPeerOptions {
  std::string name = "sift";
  // General/invertedSearch = true: one FLANN index over all models' descriptors, built at Learn;
  // each scene descriptor's surviving match goes to the model owning its nearest neighbour.
  // false: the scene's descriptors are indexed per image and every model is queried against them.
  bool inverted_search = true;
  float ratio = 0.8f;  // NearestNeighbor/nndrRatio
  RatioTest ratio_test = RatioTest::kSquaredAtMost;
  double ransac_threshold_px = 3;  // Homography/ransacReprojThr, also OpenCV's default
  int min_inliers = 10;            // Homography/minimumInliers
  int kd_trees = 4;                // NearestNeighbor/KDTree_trees, also FLANN's default
  int checks = 32;                 // NearestNeighbor/search_checks, also FLANN's default
};

// "sift_per_model", the bench's peer until it ran find_object's default mode: the scene indexed,
// each model queried against it, Lowe ratio 0.75 on distances as in OpenCV's feature_homography
// tutorial (ratio_thresh = 0.75f). Everything else as SiftPeerOptions.
SiftPeerOptions SiftPerModelOptions();

std::unique_ptr<PlanarPipeline> MakeSiftPipeline(const SiftPeerOptions& options = {});

}  // namespace bench

#endif  // RECOGNITION_BENCH_SIFT_PIPELINE_H_
