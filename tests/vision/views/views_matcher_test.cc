#include "vision/views/views_matcher.h"

#include <gtest/gtest.h>

#include "tests/vision/views/views_test_scene.h"

namespace vision {
namespace {

using testing::TestCamera;
using testing::TestObject;
using testing::TestPoints;
using testing::TestPose;
using testing::TestViews;

class ViewsMatcherTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (unsigned i = 0; i < 2; ++i) {
      objects_.push_back(TestObject(15, 20 + i));
      models_.push_back(LearnViewsModel(TestViews(objects_.back(), 30, 30 + i)).value());
    }
  }
  static std::vector<const ViewsModel*> Models() { return {&models_[0], &models_[1]}; }
  static std::vector<std::vector<Eigen::Vector3d>> objects_;
  static std::vector<ViewsModel> models_;
};

std::vector<std::vector<Eigen::Vector3d>> ViewsMatcherTest::objects_;
std::vector<ViewsModel> ViewsMatcherTest::models_;

TEST_F(ViewsMatcherTest, PicksTheRightObjectAndItsPose) {
  std::mt19937 rng(40);
  const SE3 truth = TestPose(rng);
  const std::vector<Eigen::Vector2d> points = TestPoints(&objects_[1], truth, 1.0, 15, rng);
  const auto result = ClassifyViews(Models(), TestCamera(), points);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->detections.size(), 2u);
  EXPECT_EQ(result->best, 1);
  EXPECT_TRUE(result->detections[1].present);
  EXPECT_FALSE(result->detections[0].present);
  EXPECT_LT(
      RotationDistanceDeg(result->detections[1].camera_from_object.rotation(), truth.rotation()),
      2.0);
  EXPECT_LT((result->detections[1].camera_from_object.translation() - truth.translation()).norm(),
            0.01);
}

TEST_F(ViewsMatcherTest, BackgroundOnlyIsAbsent) {
  std::mt19937 rng(41);
  const std::vector<Eigen::Vector2d> points = TestPoints(nullptr, SE3(), 1.0, 30, rng);
  const auto result = ClassifyViews(Models(), TestCamera(), points);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->best, -1);
  const auto none = MatchViewsModel(models_[0], TestCamera(), {});
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->present);
}

TEST_F(ViewsMatcherTest, CancelledAndInvalidInputs) {
  std::mt19937 rng(42);
  const std::vector<Eigen::Vector2d> points = TestPoints(&objects_[0], TestPose(rng), 1.0, 15, rng);
  const auto cancelled = MatchViewsModel(models_[0], TestCamera(), points, {}, [] { return true; });
  EXPECT_EQ(cancelled.status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(MatchViewsModel(ViewsModel{}, TestCamera(), points).status().code(),
            absl::StatusCode::kInvalidArgument);
  std::vector<Eigen::Vector2d> bad = points;
  bad[0].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(MatchViewsModel(models_[0], TestCamera(), bad).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vision
