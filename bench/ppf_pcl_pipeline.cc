#include "bench/ppf_pcl_pipeline.h"

#include <pcl/console/print.h>
#include <pcl/features/normal_3d.h>
#include <pcl/features/ppf.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl/registration/ppf_registration.h>
#include <pcl/search/kdtree.h>

#include <cmath>
#include <memory>
#include <vector>

#include "absl/status/status.h"

namespace bench {
namespace {

using Cloud = pcl::PointCloud<pcl::PointNormal>;

double Radians(double degrees) { return degrees / 180 * M_PI; }

// `in` on a VoxelGrid of `leaf`: one point per occupied voxel, the centroid of its points (and of
// their normals when `in` has them; else the normals stay zero).
Cloud::Ptr Subsample(const vision::OrientedCloud& in, float leaf) {
  Cloud::Ptr full(new Cloud);
  full->reserve(in.points.size());
  for (size_t i = 0; i < in.points.size(); ++i) {
    pcl::PointNormal p;
    p.getVector3fMap() = in.points[i];
    if (!in.normals.empty()) p.getNormalVector3fMap() = in.normals[i];
    full->push_back(p);
  }
  pcl::VoxelGrid<pcl::PointNormal> grid;
  grid.setInputCloud(full);
  grid.setLeafSize(leaf, leaf, leaf);
  Cloud::Ptr out(new Cloud);
  grid.filter(*out);
  return out;
}

// Unit normals, which the pair feature's angles assume: a voxel's mean normal is shorter than
// one, and none at all where the two sides of a thin part cancel in one voxel or where
// NormalEstimation had too few neighbours (NaN): those points are dropped.
Cloud::Ptr KeepUnitNormals(const Cloud& in) {
  Cloud::Ptr out(new Cloud);
  out->reserve(in.size());
  for (pcl::PointNormal p : in) {
    const float n = p.getNormalVector3fMap().norm();
    if (!std::isfinite(n) || n < 1e-6f) continue;
    p.getNormalVector3fMap() /= n;
    out->push_back(p);
  }
  return out;
}

class PclPpfPipeline : public PpfPipeline {
 public:
  PclPpfPipeline(std::string name, const PclPpfOptions& options)
      : name_(std::move(name)), options_(options) {
    // PPFRegistration reports each align() (accumulator size, cluster votes) at PCL_INFO, on
    // stdout, where the bench prints its table.
    pcl::console::setVerbosityLevel(pcl::console::L_WARN);
  }

  std::string_view name() const override { return name_; }
  bool decisive() const override { return false; }

  absl::Status Learn(const vision::OrientedCloud& model) override {
    hash_map_.reset();
    if (model.normals.size() != model.points.size() || model.points.empty()) {
      return absl::InvalidArgumentError("the PCL peer needs a model with normals");
    }
    std::vector<Eigen::Vector3d> points;
    points.reserve(model.points.size());
    for (const Eigen::Vector3f& p : model.points) points.push_back(p.cast<double>());
    diameter_ = PointSetDiameter(points);
    model_ = KeepUnitNormals(*Subsample(model, static_cast<float>(options_.leaf * diameter_)));
    if (model_->size() < 2) return absl::InvalidArgumentError("model subsampled to < 2 points");

    pcl::PPFEstimation<pcl::PointNormal, pcl::PointNormal, pcl::PPFSignature> estimation;
    estimation.setInputCloud(model_);
    estimation.setInputNormals(model_);
    pcl::PointCloud<pcl::PPFSignature>::Ptr features(new pcl::PointCloud<pcl::PPFSignature>);
    estimation.compute(*features);
    hash_map_ = std::make_shared<pcl::PPFHashMapSearch>(
        static_cast<float>(Radians(options_.angle_step_deg)),
        static_cast<float>(options_.distance_step * diameter_));
    hash_map_->setInputFeatureCloud(features);
    return absl::OkStatus();
  }

  absl::StatusOr<std::vector<Hypothesis>> Recognize(const vision::OrientedCloud& scene) override {
    if (hash_map_ == nullptr) return absl::FailedPreconditionError("no model learned");
    Cloud::Ptr sampled = Subsample(scene, static_cast<float>(options_.leaf * diameter_));
    if (scene.normals.empty() && !sampled->empty()) {
      pcl::NormalEstimation<pcl::PointNormal, pcl::Normal> estimation;
      estimation.setInputCloud(sampled);
      estimation.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointNormal>>());
      estimation.setKSearch(options_.normal_neighbours);
      estimation.setViewPoint(0, 0, 0);
      pcl::PointCloud<pcl::Normal> normals;
      estimation.compute(normals);
      for (size_t i = 0; i < sampled->size(); ++i) {
        (*sampled)[i].getNormalVector3fMap() = normals[i].getNormalVector3fMap();
      }
    }
    const Cloud::Ptr target = KeepUnitNormals(*sampled);
    if (target->empty()) return std::vector<Hypothesis>{};

    pcl::PPFRegistration<pcl::PointNormal, pcl::PointNormal> registration;
    registration.setSceneReferencePointSamplingRate(options_.scene_reference_sampling_rate);
    registration.setPositionClusteringThreshold(
        static_cast<float>(options_.position_cluster * diameter_));
    registration.setRotationClusteringThreshold(
        static_cast<float>(Radians(options_.rotation_cluster_deg)));
    registration.setSearchMethod(hash_map_);
    registration.setInputSource(model_);
    registration.setInputTarget(target);
    Cloud aligned;
    registration.align(aligned);
    if (!registration.hasConverged()) return std::vector<Hypothesis>{};

    // The winning cluster's pose only: PCL keeps its vote count (and the runners-up) private, so
    // the score stays unknown (NaN).
    const Eigen::Matrix4d t = registration.getFinalTransformation().cast<double>();
    Hypothesis h;
    h.pose.rotation = t.topLeftCorner<3, 3>();
    h.pose.translation = t.topRightCorner<3, 1>();
    return std::vector<Hypothesis>{h};
  }

 private:
  std::string name_;
  PclPpfOptions options_;
  double diameter_ = 0;
  Cloud::Ptr model_;
  pcl::PPFHashMapSearch::Ptr hash_map_;
};

}  // namespace

std::unique_ptr<PpfPipeline> MakePclPpfPipeline(std::string name, const PclPpfOptions& options) {
  return std::make_unique<PclPpfPipeline>(std::move(name), options);
}

}  // namespace bench
