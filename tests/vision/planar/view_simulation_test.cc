#include "vision/planar/view_simulation.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace vision {
namespace {

// A smooth random picture: sums of broad Gaussians, so a resampled view can be compared pixel by
// pixel with the original at the mapped position.
cv::Mat Smooth(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  cv::Mat noise(height / 8, width / 8, CV_32F);
  for (int y = 0; y < noise.rows; ++y)
    for (int x = 0; x < noise.cols; ++x)
      noise.at<float>(y, x) = std::uniform_real_distribution<float>(30, 225)(rng);
  cv::Mat big, gray;
  cv::resize(noise, big, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
  cv::GaussianBlur(big, big, cv::Size(), 6);
  big.convertTo(gray, CV_8U);
  return gray;
}

TEST(SimulateTilt, MapsAreInverseAndCompressByTheTilt) {
  const cv::Mat model = Smooth(320, 240, 3);
  for (double direction : {0.0, 36.0, 90.0, 144.0}) {
    const SimulatedView view = SimulateTilt(model, 2.0, direction);
    const Point2d p = ApplyAffine(view.to_view, 100, 70);
    const Point2d q = ApplyAffine(view.to_model, p.x, p.y);
    EXPECT_NEAR(q.x, 100, 1e-9);
    EXPECT_NEAR(q.y, 70, 1e-9);
    // The model area shrinks by the tilt: |det| = 1 / 2.
    const cv::Matx23d& a = view.to_view;
    EXPECT_NEAR(std::abs(a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0)), 0.5, 0.01) << direction;
    // Unit vector along `direction` (counter-clockwise on screen) is halved, its normal kept.
    const double r = direction * CV_PI / 180;
    const double along = std::hypot(a(0, 0) * std::cos(r) - a(0, 1) * std::sin(r),
                                    a(1, 0) * std::cos(r) - a(1, 1) * std::sin(r));
    const double across = std::hypot(a(0, 0) * std::sin(r) + a(0, 1) * std::cos(r),
                                     a(1, 0) * std::sin(r) + a(1, 1) * std::cos(r));
    EXPECT_NEAR(along, 0.5, 0.01) << direction;
    EXPECT_NEAR(across, 1.0, 0.01) << direction;
  }
}

TEST(SimulateTilt, ViewShowsTheModelWhereTheMapPutsIt) {
  const cv::Mat model = Smooth(320, 240, 5);
  const SimulatedView view = SimulateTilt(model, 2.0, 30);
  int compared = 0;
  for (int y = 0; y < view.gray.rows; y += 7) {
    for (int x = 0; x < view.gray.cols; x += 7) {
      if (view.inside.at<float>(y, x) < 3) continue;
      const Point2d p = ApplyAffine(view.to_model, x, y);
      ASSERT_GE(p.x, -1);
      ASSERT_GE(p.y, -1);
      ASSERT_LE(p.x, model.cols);
      ASSERT_LE(p.y, model.rows);
      cv::Mat pixel;
      cv::getRectSubPix(model, cv::Size(1, 1), cv::Point2f(p.x, p.y), pixel);
      EXPECT_NEAR(view.gray.at<uint8_t>(y, x), pixel.at<uint8_t>(0, 0), 4) << x << "," << y;
      ++compared;
    }
  }
  EXPECT_GT(compared, 200);
}

TEST(SimulateTilt, InsideIsZeroOffTheModelAndGrowsInward) {
  const cv::Mat model(200, 300, CV_8UC1, cv::Scalar(100));
  const SimulatedView view = SimulateTilt(model, 2.0, 45);
  // The turned model's canvas corners are not the model.
  EXPECT_EQ(view.inside.at<float>(0, 0), 0);
  EXPECT_EQ(view.inside.at<float>(view.inside.rows - 1, view.inside.cols - 1), 0);
  const Point2d centre = ApplyAffine(view.to_view, 149.5, 99.5);
  EXPECT_GT(view.inside.at<float>(static_cast<int>(centre.y), static_cast<int>(centre.x)), 30);
}

TEST(SimulateTilt, TiltOneIsATurnOnly) {
  const cv::Mat model = Smooth(160, 120, 9);
  const SimulatedView view = SimulateTilt(model, 1.0, 0);
  EXPECT_EQ(view.gray.size(), model.size());
  EXPECT_LE(cv::norm(view.gray, model, cv::NORM_INF), 1);
}

}  // namespace
}  // namespace vision
