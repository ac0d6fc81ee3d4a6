#include "bench/snake_scenes.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace bench {
namespace {

TEST(SnakeScenesTest, PolygonMaskCountsPixelCentresInside) {
  // The square [1.5, 4.5] x [0.5, 2.5] holds the centres x 2..4, y 1..2.
  const cv::Mat m = PolygonMask({{1.5, 0.5}, {4.5, 0.5}, {4.5, 2.5}, {1.5, 2.5}}, {8, 4});
  EXPECT_EQ(cv::countNonZero(m), 6);
  EXPECT_EQ(m.at<uint8_t>(1, 2), 255);
  EXPECT_EQ(m.at<uint8_t>(2, 4), 255);
  EXPECT_EQ(m.at<uint8_t>(0, 2), 0);
  EXPECT_EQ(m.at<uint8_t>(1, 5), 0);
  EXPECT_DOUBLE_EQ(MaskIou(m, m), 1.0);
  EXPECT_DOUBLE_EQ(MaskIou(m, cv::Mat::zeros(m.size(), CV_8UC1)), 0.0);
}

TEST(SnakeScenesTest, DeterministicNonConvexMovingBlobWithExactMasks) {
  SnakeSceneOptions o;
  o.frames = 12;
  absl::StatusOr<SnakeSequence> a = RenderSnakeSequence(o), b = RenderSnakeSequence(o);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_EQ(a->frames.size(), 12u);
  ASSERT_EQ(a->masks.size(), 12u);
  for (int i = 0; i < 12; ++i) {
    ASSERT_EQ(a->frames[i].type(), CV_8UC1);
    EXPECT_EQ(cv::norm(a->frames[i], b->frames[i], cv::NORM_INF), 0);
    const std::vector<cv::Point2d>& outline = a->outlines[i];
    std::vector<cv::Point2f> f(outline.begin(), outline.end()), hull;
    const double area = cv::contourArea(f);
    cv::convexHull(f, hull);
    EXPECT_GT(cv::contourArea(hull), 1.05 * area) << "frame " << i << " is nearly convex";
    EXPECT_NEAR(cv::countNonZero(a->masks[i]), area, 0.01 * area);
    // The blob is brighter than the background: the mask's mean exceeds the rest by about the
    // contrast.
    const double inside = cv::mean(a->frames[i], a->masks[i])[0];
    const double outside = cv::mean(a->frames[i], a->masks[i] == 0)[0];
    EXPECT_NEAR(inside - outside, o.contrast, 8);
  }
  // It moves: consecutive masks overlap but differ.
  const double iou = MaskIou(a->masks[0], a->masks[1]);
  EXPECT_LT(iou, 0.97);
  EXPECT_GT(iou, 0.7);
  SnakeSceneOptions other = o;
  other.seed = 2;
  EXPECT_GT(cv::norm(RenderSnakeSequence(other)->frames[0], a->frames[0], cv::NORM_L1), 0);
}

TEST(SnakeScenesTest, BadOptionsAreInvalidArgument) {
  SnakeSceneOptions o;
  o.frames = 1;
  EXPECT_EQ(RenderSnakeSequence(o).status().code(), absl::StatusCode::kInvalidArgument);
  o = {};
  o.radius_px = 200;
  EXPECT_EQ(RenderSnakeSequence(o).status().code(), absl::StatusCode::kInvalidArgument);
  o = {};
  o.supersample = 0;
  EXPECT_EQ(RenderSnakeSequence(o).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace bench
