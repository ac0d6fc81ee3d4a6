#include "vision/views/point_features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <random>

namespace vision {
namespace {

// A Gaussian-windowed saddle centred at `at` (sub-pixel) on a flat backdrop.
void DrawSaddle(cv::Mat& image, const Eigen::Vector2d& at) {
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const double dx = x - at.x(), dy = y - at.y();
      if (dx * dx + dy * dy > 144) continue;
      const double v = 70 * std::tanh(dx / 0.8) * std::tanh(dy / 0.8) *
                       std::exp(-(dx * dx + dy * dy) / (2 * 3.5 * 3.5));
      image.at<float>(y, x) += static_cast<float>(v);
    }
  }
}

TEST(PointFeatures, FindsEverySaddleWellUnderAPixel) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(20, 140);
  cv::Mat image(160, 160, CV_32F, cv::Scalar(150));
  std::vector<Eigen::Vector2d> truth;
  for (int i = 0; i < 8; ++i) {
    Eigen::Vector2d p(u(rng), u(rng));
    bool clear = true;
    for (const Eigen::Vector2d& q : truth) clear = clear && (p - q).norm() > 20;
    if (!clear) continue;
    truth.push_back(p);
    DrawSaddle(image, p);
  }
  cv::Mat gray;
  image.convertTo(gray, CV_8U);
  const auto found = DetectPointFeatures(gray);
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_EQ(found->size(), truth.size());
  for (const Eigen::Vector2d& t : truth) {
    double best = 1e9;
    for (const Eigen::Vector2d& f : *found) best = std::min(best, (f - t).norm());
    EXPECT_LT(best, 0.3) << "saddle at " << t.transpose();
  }
}

TEST(PointFeatures, RefusesBadImagesAndOptions) {
  EXPECT_EQ(DetectPointFeatures(cv::Mat()).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DetectPointFeatures(cv::Mat(10, 10, CV_32F)).status().code(),
            absl::StatusCode::kInvalidArgument);
  PointFeatureOptions bad;
  bad.quality_level = 0;
  EXPECT_EQ(DetectPointFeatures(cv::Mat(10, 10, CV_8U, cv::Scalar(0)), bad).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vision
