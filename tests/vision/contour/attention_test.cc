#include "vision/contour/attention.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace vision {
namespace {

// A 320x240 frame of gray 60 with mild noise and a textured 60x60 square at `corner`.
cv::Mat Frame(cv::Point corner, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat frame(240, 320, CV_8UC1);
  rng.fill(frame, cv::RNG::NORMAL, 60, 2);
  cv::Mat texture(60, 60, CV_8UC1);
  cv::RNG(7).fill(texture, cv::RNG::UNIFORM, 120, 220);
  texture.copyTo(frame(cv::Rect(corner, cv::Size(60, 60))));
  return frame;
}

TEST(AttentionTest, MovedSquareGivesARegionAroundItAndAFourSidedPolygon) {
  const cv::Mat a = Frame({100, 80}, 1), b = Frame({110, 86}, 2);
  absl::StatusOr<AttentionResult> r = FindMovingRegion(a, b);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_TRUE(r->found);
  EXPECT_EQ(r->regions, 1);
  // The union of both squares is x 100..170, y 80..146; the mean filter widens it by at most
  // its half width (2 working pixels, 5 input pixels across, 4 down).
  const cv::Rect expected(100, 80, 70, 66);
  EXPECT_NEAR(r->box.x, expected.x, 6);
  EXPECT_NEAR(r->box.y, expected.y, 6);
  EXPECT_NEAR(r->box.br().x, expected.br().x, 6);
  EXPECT_NEAR(r->box.br().y, expected.br().y, 6);
  EXPECT_GE(r->polygon.size(), 4u);
  EXPECT_LE(r->polygon.size(), 8u);
  for (const cv::Point2d& p : r->polygon) {
    EXPECT_GE(p.x, expected.x - 6);
    EXPECT_LE(p.x, expected.br().x + 6);
    EXPECT_GE(p.y, expected.y - 6);
    EXPECT_LE(p.y, expected.br().y + 6);
  }
  ASSERT_EQ(r->mask.size(), cv::Size(128, 128));
  EXPECT_NEAR(r->area_fraction, 70.0 * 66 / (320 * 240), 0.02);
}

TEST(AttentionTest, ChainCodeWalksTheMaskBoundaryBackToItsStart) {
  absl::StatusOr<AttentionResult> r = FindMovingRegion(Frame({100, 80}, 1), Frame({110, 86}, 2));
  ASSERT_TRUE(r.ok() && r->found);
  ASSERT_FALSE(r->chain_code.empty());
  static constexpr int kDx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
  static constexpr int kDy[8] = {0, -1, -1, -1, 0, 1, 1, 1};
  cv::Point p = r->chain_start;
  for (uint8_t code : r->chain_code) {
    ASSERT_LT(code, 8);
    ASSERT_EQ(r->mask.at<uint8_t>(p), 255) << p;
    p += cv::Point(kDx[code], kDy[code]);
  }
  EXPECT_EQ(p, r->chain_start);
}

TEST(AttentionTest, NoMotionIsNoRegion) {
  // Two noise draws of the same scene, then one with strong noise (sigma 12, 6 times the
  // first's): the threshold follows the noise.
  const cv::Mat a = Frame({100, 80}, 1), b = Frame({100, 80}, 2);
  cv::Mat noise(a.size(), CV_32F), noisy_a, noisy_b;
  cv::RNG(3).fill(noise, cv::RNG::NORMAL, 0, 12);
  a.convertTo(noisy_a, CV_32F);
  cv::Mat(noisy_a + noise).convertTo(noisy_a, CV_8U);
  cv::RNG(4).fill(noise, cv::RNG::NORMAL, 0, 12);
  b.convertTo(noisy_b, CV_32F);
  cv::Mat(noisy_b + noise).convertTo(noisy_b, CV_8U);
  for (const auto& [p, q] : {std::pair{a, b}, std::pair{noisy_a, noisy_b}}) {
    absl::StatusOr<AttentionResult> r = FindMovingRegion(p, q);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_FALSE(r->found);
    EXPECT_EQ(r->regions, 0);
    EXPECT_TRUE(r->polygon.empty());
  }
}

TEST(AttentionTest, NonSquareFramesMapBackWithBothScales) {
  // 640x200: x scaled by 5, y by 1.5625.
  cv::Mat a(200, 640, CV_8UC1, cv::Scalar(50)), b = a.clone();
  cv::rectangle(a, cv::Rect(300, 50, 100, 100), cv::Scalar(200), cv::FILLED);
  cv::rectangle(b, cv::Rect(300, 50, 100, 100), cv::Scalar(120), cv::FILLED);
  absl::StatusOr<AttentionResult> r = FindMovingRegion(a, b);
  ASSERT_TRUE(r.ok() && r->found);
  EXPECT_NEAR(r->box.x, 300, 12);
  EXPECT_NEAR(r->box.br().x, 400, 12);
  EXPECT_NEAR(r->box.y, 50, 5);
  EXPECT_NEAR(r->box.br().y, 150, 5);
}

TEST(AttentionTest, BadInputIsInvalidArgument) {
  const cv::Mat a = Frame({100, 80}, 1);
  EXPECT_EQ(FindMovingRegion(cv::Mat(), a).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FindMovingRegion(a, a(cv::Rect(0, 0, 100, 100)).clone()).status().code(),
            absl::StatusCode::kInvalidArgument);
  cv::Mat color;
  cv::cvtColor(a, color, cv::COLOR_GRAY2BGR);
  EXPECT_EQ(FindMovingRegion(color, color).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FindMovingRegion(cv::Mat(8, 8, CV_8UC1), cv::Mat(8, 8, CV_8UC1)).status().code(),
            absl::StatusCode::kInvalidArgument);
  AttentionOptions even;
  even.mean_filter_px = 4;
  EXPECT_EQ(FindMovingRegion(a, a, even).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vision
