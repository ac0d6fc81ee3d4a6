// A second peer: PCL's pcl::PPFRegistration (Drost's PPF as Alexandru-Eugen Ichim implemented it),
// run the way its app apps/src/ppf_object_recognition.cpp runs it. It gives one pose, no
// presence decision. Its cost grows much faster than the model's N^2 pairs: PPFHashMapSearch's
// hash XORs the small bin indices (384 distinct values for ~67k keys here), so each insertion and
// look-up walks a long bucket. On Mian rs1 (12k) the parasaurolophus (297 subsampled points)
// learns in 0.2 s and matches in 0.1 s; the chef (652) in 18 s and 2.9 s.
#ifndef RECOGNITION_BENCH_PPF_PCL_PIPELINE_H_
#define RECOGNITION_BENCH_PPF_PCL_PIPELINE_H_

#include <memory>
#include <string>

#include "bench/ppf_pipeline.h"

namespace bench {

struct PclPpfOptions {
  // VoxelGrid leaf for the model and the scene, in model diameters: 0.05, our ddist and the
  // distance step below. The app uses a fixed 0.02 m leaf for both, its data's scale.
  double leaf = 0.05;
  // PPFHashMapSearch(12 deg, 0.05): the app's values (12 deg is also the class default). The
  // app's distance step is in metres; made 0.05 of the model diameter here, our ddist.
  double angle_step_deg = 12;
  double distance_step = 0.05;
  // setSceneReferencePointSamplingRate(10): the app's value (every 10th subsampled scene point
  // a reference point).
  int scene_reference_sampling_rate = 10;
  // setPositionClusteringThreshold(0.2 m) and setRotationClusteringThreshold(30 deg): the app's
  // values, the position one made 0.1 of the model diameter (our correct-pose tolerance).
  double position_cluster = 0.1;
  double rotation_cluster_deg = 30;
  // Scenes without normals: pcl::NormalEstimation over the 10 nearest subsampled points (k = 10,
  // as PCL's test_registration.cpp point-to-plane test), oriented toward the sensor at the origin
  // (setViewPoint(0, 0, 0)). Not the app's radius: its 0.05 m is 2.5 of its leaves, while 0.05
  // of the diameter is one of ours, too few neighbours for a plane.
  int normal_neighbours = 10;
};

std::unique_ptr<PpfPipeline> MakePclPpfPipeline(std::string name,
                                                const PclPpfOptions& options = {});

}  // namespace bench

#endif  // RECOGNITION_BENCH_PPF_PCL_PIPELINE_H_
