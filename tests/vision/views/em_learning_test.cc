#include "vision/views/em_learning.h"

#include <gtest/gtest.h>

#include "tests/vision/views/views_test_scene.h"

namespace vision {
namespace {

using testing::TestObject;
using testing::TestViews;

TEST(EmLearning, LearnsEveryFeatureWithinOnePercentOfTheSize) {
  const std::vector<Eigen::Vector3d> object = TestObject(12, 5);
  const std::vector<PosedPoints> views = TestViews(object, 20, 6);  // 50 % background points
  const auto model = LearnViewsModel(views);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->features.size(), object.size());
  for (const Eigen::Vector3d& p : object) {
    double best = 1e9;
    for (const ViewsFeature& f : model->features) best = std::min(best, (f.mean - p).norm());
    EXPECT_LT(best, 0.01 * model->size) << p.transpose();
  }
  // Half the points are background and each feature is seen in every view.
  EXPECT_NEAR(model->background_weight, 0.5, 0.05);
  EXPECT_GT(model->min_depth, 0.4);
  EXPECT_LT(model->max_depth, 0.8);
}

void ExpectInvalid(const std::vector<PosedPoints>& views, const char* what) {
  const auto model = LearnViewsModel(views);
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(model.status().message().find(what), std::string::npos) << model.status();
}

TEST(EmLearning, BadInputsAreInvalidArgumentNamingTheProblem) {
  const std::vector<Eigen::Vector3d> object = TestObject(6, 7);
  std::vector<PosedPoints> views = TestViews(object, 6, 8);
  ExpectInvalid({views.begin(), views.begin() + 2}, "at least 3 views");
  std::vector<PosedPoints> bad = views;
  bad[1].camera_from_object = SE3(2 * Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1));
  ExpectInvalid(bad, "view 1: camera_from_object is not a rotation");
  bad = views;
  bad[2].camera_from_object = SE3(-Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1));
  ExpectInvalid(bad, "view 2: camera_from_object is not a rotation");
  bad = views;
  bad[3].points.clear();
  ExpectInvalid(bad, "view 3: no point features");
  bad = views;
  bad[0].camera.reset();
  ExpectInvalid(bad, "view 0: missing intrinsics");
  // Points that no 3D feature explains: every view's points scattered at random.
  bad = views;
  for (size_t j = 0; j < bad.size(); ++j)
    for (Eigen::Vector2d& p : bad[j].points) p = Eigen::Vector2d(37.0 * j + 3, 11.0 * j + 5);
  ExpectInvalid(bad, "no 3D point is seen consistently");
}

TEST(EmLearning, StopRequestedCancels) {
  const std::vector<PosedPoints> views = TestViews(TestObject(6, 9), 8, 10);
  const auto model = LearnViewsModel(views, {}, [] { return true; });
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.status().code(), absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace vision
