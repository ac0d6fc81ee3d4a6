#include "vision/contour/snake.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace vision {
namespace {

constexpr double kPi = std::numbers::pi;

std::vector<cv::Point2d> Circle(cv::Point2d centre, double radius, int points) {
  std::vector<cv::Point2d> c;
  for (int i = 0; i < points; ++i) {
    const double a = 2 * kPi * i / points;
    c.push_back(centre + radius * cv::Point2d(std::cos(a), std::sin(a)));
  }
  return c;
}

// Gray 60 with noise (sigma 3) and a disc of gray 180, anti-aliased.
cv::Mat DiscFrame(cv::Size size, cv::Point2d centre, double radius, uint64_t seed) {
  cv::Mat frame(size, CV_8UC1, cv::Scalar(60));
  cv::circle(frame, cv::Point(cvRound(centre.x * 16), cvRound(centre.y * 16)),
             cvRound(radius * 16), cv::Scalar(180), cv::FILLED, cv::LINE_AA, 4);
  cv::Mat noise(size, CV_8SC1);
  cv::RNG(seed).fill(noise, cv::RNG::NORMAL, 0, 3);
  cv::Mat out;
  cv::add(frame, noise, out, cv::noArray(), CV_8U);
  return out;
}

double Iou(const std::vector<cv::Point2d>& polygon, cv::Point2d centre, double radius,
           cv::Size size) {
  cv::Mat a = cv::Mat::zeros(size, CV_8UC1), b = a.clone();
  std::vector<cv::Point> p;
  for (const cv::Point2d& q : polygon) p.emplace_back(cvRound(q.x * 16), cvRound(q.y * 16));
  cv::fillPoly(a, std::vector<std::vector<cv::Point>>{p}, 255, cv::LINE_8, 4);
  cv::circle(b, cv::Point(cvRound(centre.x * 16), cvRound(centre.y * 16)), cvRound(radius * 16),
             255, cv::FILLED, cv::LINE_8, 4);
  return cv::countNonZero(a & b) / static_cast<double>(cv::countNonZero(a | b));
}

TEST(SnakeTest, ResampleClosedSpacesPointsEvenly) {
  const std::vector<cv::Point2d> square = {{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  const std::vector<cv::Point2d> r = ResampleClosed(square, 2.5, 4, 100);
  ASSERT_EQ(r.size(), 16u);
  for (size_t i = 0; i < r.size(); ++i) {
    EXPECT_NEAR(cv::norm(r[(i + 1) % r.size()] - r[i]), 2.5, 1e-9) << i;
  }
  EXPECT_EQ(ResampleClosed(square, 0.01, 4, 50).size(), 50u);
  EXPECT_EQ(ResampleClosed(square, 100, 8, 50).size(), 8u);
}

TEST(SnakeTest, ConvergesOntoADrawnCircleFromALargerOne) {
  const cv::Point2d centre(64, 60);
  const cv::Mat image = DiscFrame({128, 128}, centre, 25, 1);
  for (SnakeMethod method : {SnakeMethod::kGreedy, SnakeMethod::kKass}) {
    SnakeOptions options;
    options.method = method;
    absl::StatusOr<SnakeResult> r = FitSnake(image, Circle(centre, 35, 12), options);
    ASSERT_TRUE(r.ok()) << r.status();
    double worst = 0;
    for (const cv::Point2d& p : r->points) {
      worst = std::max(worst, std::abs(cv::norm(p - centre) - 25));
    }
    EXPECT_LT(worst, 1.0) << "method " << static_cast<int>(method);
    EXPECT_GT(r->edge_fraction, 0.95);
    EXPECT_NEAR(r->area_px, kPi * 25 * 25, 0.06 * kPi * 25 * 25);
    EXPECT_LT(r->iterations, options.max_iterations);
  }
}

TEST(SnakeTest, CollapsesWithoutEdges) {
  const cv::Mat flat = DiscFrame({128, 128}, {64, 64}, 0, 2);
  absl::StatusOr<SnakeResult> r = FitSnake(flat, Circle({64, 64}, 20, 12));
  ASSERT_TRUE(r.ok());
  EXPECT_LT(r->edge_fraction, 0.2);
  EXPECT_LT(r->area_px, kPi * 20 * 20 / 2);
}

TEST(SnakeTest, FitSnakeRejectsBadInput) {
  const cv::Mat image = DiscFrame({64, 64}, {32, 32}, 10, 1);
  const std::vector<cv::Point2d> c = Circle({32, 32}, 15, 8);
  EXPECT_EQ(FitSnake(cv::Mat(), c).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FitSnake(image, {{1, 1}, {2, 2}}).status().code(),
            absl::StatusCode::kInvalidArgument);
  cv::Mat color;
  cv::cvtColor(image, color, cv::COLOR_GRAY2BGR);
  EXPECT_EQ(FitSnake(color, c).status().code(), absl::StatusCode::kInvalidArgument);
  SnakeOptions bad;
  bad.spacing_px = 0;
  EXPECT_EQ(FitSnake(image, c, bad).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ContourTrackerTest, FollowsAMovingDisc) {
  const cv::Size size(320, 240);
  ContourTracker tracker;
  int frame = 0;
  for (; frame < 40; ++frame) {
    const cv::Point2d centre(90 + 4 * frame, 100 + 1.5 * frame);
    absl::StatusOr<ContourStep> step = tracker.Step(DiscFrame(size, centre, 40, frame));
    ASSERT_TRUE(step.ok()) << step.status();
    if (frame == 0) {
      EXPECT_EQ(step->state, ContourState::kSearching);  // attention needs two frames
      EXPECT_TRUE(step->contour.empty());
      continue;
    }
    ASSERT_EQ(step->state, ContourState::kTracking) << "frame " << frame;
    EXPECT_GE(Iou(step->contour, centre, 40, size), 0.9) << "frame " << frame;
    EXPECT_TRUE(step->region.contains(cv::Point(cvRound(centre.x), cvRound(centre.y))));
    EXPECT_GT(step->quality, 0.5);
  }
  // The disc vanishes: the contour is lost, not kept on nothing.
  absl::StatusOr<ContourStep> step = tracker.Step(DiscFrame(size, {0, 0}, 0, 100));
  ASSERT_TRUE(step.ok());
  step = tracker.Step(DiscFrame(size, {0, 0}, 0, 101));
  ASSERT_TRUE(step.ok());
  EXPECT_EQ(step->state, ContourState::kLost);
  EXPECT_TRUE(step->contour.empty());
}

TEST(ContourTrackerTest, NothingMovingKeepsSearching) {
  ContourTracker tracker;
  for (int i = 0; i < 5; ++i) {
    absl::StatusOr<ContourStep> step = tracker.Step(DiscFrame({320, 240}, {160, 120}, 40, i));
    ASSERT_TRUE(step.ok());
    EXPECT_EQ(step->state, ContourState::kSearching);
    EXPECT_TRUE(step->contour.empty());
    EXPECT_TRUE(step->region.empty());
    EXPECT_EQ(step->attention_ran, i > 0);
  }
}

TEST(ContourTrackerTest, BadFramesAreInvalidArgumentAndLeaveTheTrackerAsItWas) {
  ContourTracker tracker;
  ASSERT_TRUE(tracker.Step(DiscFrame({320, 240}, {100, 100}, 40, 1)).ok());
  ASSERT_TRUE(tracker.Step(DiscFrame({320, 240}, {106, 100}, 40, 2)).ok());
  ASSERT_EQ(tracker.state(), ContourState::kTracking);
  EXPECT_EQ(tracker.Step(cv::Mat()).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(tracker.Step(DiscFrame({160, 120}, {50, 50}, 20, 3)).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(tracker.Step(cv::Mat(240, 320, CV_8UC3)).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(tracker.Step(DiscFrame({320, 240}, {112, 100}, 40, 4), [] { return true; })
                .status()
                .code(),
            absl::StatusCode::kCancelled);
  EXPECT_EQ(tracker.state(), ContourState::kTracking);
  absl::StatusOr<ContourStep> step = tracker.Step(DiscFrame({320, 240}, {112, 100}, 40, 5));
  ASSERT_TRUE(step.ok());
  EXPECT_EQ(step->state, ContourState::kTracking);
  tracker.Reset();
  EXPECT_EQ(tracker.state(), ContourState::kSearching);
  EXPECT_TRUE(tracker.Step(DiscFrame({160, 120}, {50, 50}, 20, 6)).ok());  // a new stream
}

}  // namespace
}  // namespace vision
