#include "bench/ppf_opencv_pipeline.h"

#include <opencv2/core.hpp>
#include <opencv2/surface_matching.hpp>
#include <opencv2/surface_matching/ppf_helpers.hpp>

#include "absl/status/status.h"

namespace bench {
namespace {

cv::Mat ToMat(const vision::OrientedCloud& cloud) {
  const bool normals = !cloud.normals.empty();
  cv::Mat m(static_cast<int>(cloud.points.size()), normals ? 6 : 3, CV_32F);
  for (int i = 0; i < m.rows; ++i) {
    float* row = m.ptr<float>(i);
    for (int k = 0; k < 3; ++k) row[k] = cloud.points[i][k];
    if (normals) {
      for (int k = 0; k < 3; ++k) row[3 + k] = cloud.normals[i][k];
    }
  }
  return m;
}

class OpenCvPpfPipeline : public PpfPipeline {
 public:
  OpenCvPpfPipeline(std::string name, const OpenCvPpfOptions& options)
      : name_(std::move(name)), options_(options) {}

  std::string_view name() const override { return name_; }
  bool decisive() const override { return false; }

  absl::Status Learn(const vision::OrientedCloud& model) override {
    if (model.normals.size() != model.points.size() || model.points.empty()) {
      return absl::InvalidArgumentError("the OpenCV peer needs a model with normals");
    }
    model_ = ToMat(model);
    detector_ = std::make_unique<cv::ppf_match_3d::PPF3DDetector>(options_.sampling_step,
                                                                  options_.distance_step);
    try {
      detector_->trainModel(model_);
    } catch (const cv::Exception& e) {
      detector_.reset();
      return absl::InternalError(std::string("PPF3DDetector::trainModel: ") + e.what());
    }
    return absl::OkStatus();
  }

  absl::StatusOr<std::vector<Hypothesis>> Recognize(const vision::OrientedCloud& scene) override {
    if (detector_ == nullptr) return absl::FailedPreconditionError("no model learned");
    cv::Mat pc = ToMat(scene);
    try {
      if (pc.cols == 3) {
        cv::Mat with_normals;
        cv::ppf_match_3d::computeNormalsPC3d(pc, with_normals, options_.normal_neighbours,
                                             options_.flip_normals, cv::Vec3f(0, 0, 0));
        pc = with_normals;
      }
      std::vector<cv::ppf_match_3d::Pose3DPtr> results;
      detector_->match(pc, results, options_.scene_sample_step, options_.scene_distance);
      const size_t n = std::min<size_t>(results.size(), options_.icp_top);
      std::vector<cv::ppf_match_3d::Pose3DPtr> top(results.begin(), results.begin() + n);
      if (!top.empty()) {
        cv::ppf_match_3d::ICP icp(100, 0.005f, 2.5f, 8);
        icp.registerModelToScene(model_, pc, top);
      }
      std::vector<Hypothesis> out;
      for (const cv::ppf_match_3d::Pose3DPtr& p : top) {
        Hypothesis h;
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) h.pose.rotation(r, c) = p->pose(r, c);
          h.pose.translation[r] = p->pose(r, 3);
        }
        h.score = static_cast<double>(p->numVotes);
        out.push_back(h);
      }
      return out;
    } catch (const cv::Exception& e) {
      return absl::InternalError(std::string("surface_matching: ") + e.what());
    }
  }

 private:
  std::string name_;
  OpenCvPpfOptions options_;
  cv::Mat model_;
  std::unique_ptr<cv::ppf_match_3d::PPF3DDetector> detector_;
};

}  // namespace

std::unique_ptr<PpfPipeline> MakeOpenCvPpfPipeline(std::string name,
                                                   const OpenCvPpfOptions& options) {
  return std::make_unique<OpenCvPpfPipeline>(std::move(name), options);
}

}  // namespace bench
