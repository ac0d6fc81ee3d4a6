#include "bench/sift_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>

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

  std::string_view name() const override { return options_.name; }

  std::vector<std::string> Learn(const std::vector<ModelImage>& models) override {
    std::vector<std::string> failures;
    models_.clear();
    for (const ModelImage& m : models) {
      Model model;
      sift_->detectAndCompute(m.gray, cv::noArray(), model.keypoints, model.descriptors);
      if (model.keypoints.size() < 4) failures.push_back(m.name + ": fewer than 4 SIFT features");
      models_.push_back(std::move(model));
    }
    if (options_.inverted_search) {
      // Row r of the catalogue index is descriptor r - first_row_[m] of the model m whose range
      // holds it.
      first_row_.clear();
      catalogue_ = cv::Mat();
      for (const Model& model : models_) {
        first_row_.push_back(catalogue_.rows);
        if (!model.descriptors.empty()) catalogue_.push_back(model.descriptors);
      }
      index_.reset();
      if (catalogue_.rows >= 2) index_ = BuildIndex(catalogue_);
    }
    return failures;
  }

  absl::StatusOr<Recognition> Recognize(const cv::Mat& gray) override {
    Recognition out;
    auto t0 = std::chrono::steady_clock::now();
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    sift_->detectAndCompute(gray, cv::noArray(), keypoints, descriptors);
    out.stages.features_ms = MsSince(t0);
    if (keypoints.size() < 2) return out;

    t0 = std::chrono::steady_clock::now();
    // Per model, its matches: model points and the scene keypoints they matched.
    std::vector<std::vector<cv::Point2f>> model_pts(models_.size());
    std::vector<std::vector<int>> scene_keypoint(models_.size());
    if (options_.inverted_search) {
      if (index_ == nullptr) return out;
      cv::Mat rows, dists;
      Knn2(*index_, descriptors, rows, dists);
      for (int i = 0; i < rows.rows; ++i) {
        const int row = rows.at<int>(i, 0);
        if (!Passes(rows, dists, i)) continue;
        const size_t m =
            std::upper_bound(first_row_.begin(), first_row_.end(), row) - first_row_.begin() - 1;
        model_pts[m].push_back(models_[m].keypoints[row - first_row_[m]].pt);
        scene_keypoint[m].push_back(i);
      }
    } else {
      const std::unique_ptr<cv::flann::Index> scene_index = BuildIndex(descriptors);
      for (size_t m = 0; m < models_.size(); ++m) {
        if (models_[m].descriptors.rows < 4) continue;
        cv::Mat rows, dists;
        Knn2(*scene_index, models_[m].descriptors, rows, dists);
        for (int i = 0; i < rows.rows; ++i) {
          if (!Passes(rows, dists, i)) continue;
          const int row = rows.at<int>(i, 0);
          model_pts[m].push_back(models_[m].keypoints[i].pt);
          scene_keypoint[m].push_back(row);
        }
      }
    }
    out.stages.match_ms = MsSince(t0);

    t0 = std::chrono::steady_clock::now();
    for (size_t m = 0; m < models_.size(); ++m) {
      // Fewer matches than min_inliers can never pass; find_object does not fit those either.
      if (model_pts[m].size() < static_cast<size_t>(std::max(4, options_.min_inliers))) continue;
      std::vector<cv::Point2f> scene_pts;
      for (int k : scene_keypoint[m]) scene_pts.push_back(keypoints[k].pt);
      cv::Mat inlier_mask;
      const cv::Mat h = cv::findHomography(model_pts[m], scene_pts, cv::RANSAC,
                                           options_.ransac_threshold_px, inlier_mask);
      if (h.empty()) continue;
      const int inliers = cv::countNonZero(inlier_mask);
      if (inliers < options_.min_inliers) continue;
      Detection det;
      det.model = static_cast<int>(m);
      det.homography = cv::Matx33d(h);
      det.inliers = inliers;
      // OpenCV packs the octave in KeyPoint::octave's low byte, -1 for the doubled input.
      det.doubled_octave_inliers = 0;
      for (int j = 0; j < inlier_mask.rows; ++j) {
        const int octave = static_cast<signed char>(keypoints[scene_keypoint[m][j]].octave & 255);
        det.doubled_octave_inliers += inlier_mask.at<uchar>(j) != 0 && octave < 0;
      }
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

  // FLANN's randomised KD-trees draw from cv::theRNG(): a fixed seed keeps the peer's figures
  // repeatable from run to run. The index points into `data`, which must outlive it.
  std::unique_ptr<cv::flann::Index> BuildIndex(const cv::Mat& data) const {
    cv::theRNG() = cv::RNG(kFlannSeed);
    return std::make_unique<cv::flann::Index>(data,
                                              cv::flann::KDTreeIndexParams(options_.kd_trees));
  }

  // Two nearest neighbours of each query row: index rows (CV_32S, -1 for none) and squared L2
  // distances (CV_32F), as cv::flann::Index returns them.
  void Knn2(cv::flann::Index& index, const cv::Mat& queries, cv::Mat& rows, cv::Mat& dists) const {
    index.knnSearch(queries, rows, dists, 2, cv::flann::SearchParams(options_.checks));
  }

  // Whether query `i` has two neighbours and passes the ratio test.
  bool Passes(const cv::Mat& rows, const cv::Mat& dists, int i) const {
    if (rows.at<int>(i, 0) < 0 || rows.at<int>(i, 1) < 0) return false;
    const float nearest_sq = dists.at<float>(i, 0);
    const float second_sq = dists.at<float>(i, 1);
    switch (options_.ratio_test) {
      case RatioTest::kSquaredAtMost:
        return nearest_sq <= options_.ratio * second_sq;
      case RatioTest::kDistanceBelow:
        // The square roots as cv::FlannBasedMatcher takes them, so the per-model figures match
        // the DMatch-based code this replaced bit for bit.
        return std::sqrt(nearest_sq) < options_.ratio * std::sqrt(second_sq);
    }
    return false;
  }

  SiftPeerOptions options_;
  cv::Ptr<cv::SIFT> sift_;
  std::vector<Model> models_;
  // Inverted search only: every model's descriptors stacked in model order, and their index.
  cv::Mat catalogue_;
  std::vector<int> first_row_;
  std::unique_ptr<cv::flann::Index> index_;
};

}  // namespace

SiftPeerOptions SiftPerModelOptions() {
  SiftPeerOptions o;
  o.name = "sift_per_model";
  o.inverted_search = false;
  o.ratio = 0.75f;
  o.ratio_test = RatioTest::kDistanceBelow;
  return o;
}

std::unique_ptr<PlanarPipeline> MakeSiftPipeline(const SiftPeerOptions& options) {
  return std::make_unique<SiftPipeline>(options);
}

}  // namespace bench
