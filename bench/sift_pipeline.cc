#include "bench/sift_pipeline.h"

#include <chrono>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/flann.hpp>

namespace bench {
namespace {

constexpr uint64_t kFlannSeed = 0x5eed;

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

class SiftPipeline : public PlanarPipeline {
 public:
  explicit SiftPipeline(const SiftPeerOptions& options)
      : options_(options), sift_(cv::SIFT::create()) {}

  std::string_view name() const override { return "sift"; }

  std::vector<std::string> Learn(const std::vector<ModelImage>& models) override {
    std::vector<std::string> failures;
    models_.clear();
    for (const ModelImage& m : models) {
      Model model;
      sift_->detectAndCompute(m.gray, cv::noArray(), model.keypoints, model.descriptors);
      if (model.keypoints.size() < 4) failures.push_back(m.name + ": fewer than 4 SIFT features");
      models_.push_back(std::move(model));
    }
    return failures;
  }

  // find_object's classic mode (and OpenCV's feature_homography tutorial): index the scene's
  // descriptors once, then query every model's descriptors against it, so each model gets its own
  // ratio test and RANSAC.
  absl::StatusOr<Recognition> Recognize(const cv::Mat& gray) override {
    Recognition out;
    auto t0 = std::chrono::steady_clock::now();
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    sift_->detectAndCompute(gray, cv::noArray(), keypoints, descriptors);
    out.stages.features_ms = MsSince(t0);
    if (keypoints.size() < 2) return out;

    t0 = std::chrono::steady_clock::now();
    // FLANN's randomised KD-trees draw from cv::theRNG(): a fixed seed keeps the peer's figures
    // repeatable from run to run.
    cv::theRNG() = cv::RNG(kFlannSeed);
    cv::FlannBasedMatcher matcher(cv::makePtr<cv::flann::KDTreeIndexParams>(options_.kd_trees),
                                  cv::makePtr<cv::flann::SearchParams>(options_.checks));
    matcher.add(descriptors);
    matcher.train();
    std::vector<std::vector<cv::Point2f>> model_pts(models_.size()), scene_pts(models_.size());
    for (size_t m = 0; m < models_.size(); ++m) {
      if (models_[m].descriptors.rows < 4) continue;
      std::vector<std::vector<cv::DMatch>> knn;
      matcher.knnMatch(models_[m].descriptors, knn, 2);
      for (const std::vector<cv::DMatch>& k : knn) {
        if (k.size() == 2 && k[0].distance < options_.ratio * k[1].distance) {
          model_pts[m].push_back(models_[m].keypoints[k[0].queryIdx].pt);
          scene_pts[m].push_back(keypoints[k[0].trainIdx].pt);
        }
      }
    }
    out.stages.match_ms = MsSince(t0);

    t0 = std::chrono::steady_clock::now();
    for (size_t m = 0; m < models_.size(); ++m) {
      if (model_pts[m].size() < 4) continue;
      cv::Mat inlier_mask;
      const cv::Mat h = cv::findHomography(model_pts[m], scene_pts[m], cv::RANSAC,
                                           options_.ransac_threshold_px, inlier_mask);
      if (h.empty()) continue;
      const int inliers = cv::countNonZero(inlier_mask);
      if (inliers < options_.min_inliers) continue;
      Detection det;
      det.model = static_cast<int>(m);
      det.homography = cv::Matx33d(h);
      det.inliers = inliers;
      out.present.push_back(det);
    }
    out.stages.verify_ms = MsSince(t0);
    return out;
  }

 private:
  struct Model {
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
  };

  SiftPeerOptions options_;
  cv::Ptr<cv::SIFT> sift_;
  std::vector<Model> models_;
};

}  // namespace

std::unique_ptr<PlanarPipeline> MakeSiftPipeline(const SiftPeerOptions& options) {
  return std::make_unique<SiftPipeline>(options);
}

}  // namespace bench
