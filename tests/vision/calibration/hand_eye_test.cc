#include "vision/calibration/hand_eye.h"

#include <cmath>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bench/handeye_dataset.h"
#include "tests/test_data.h"

namespace vision {
namespace {

using ::testing::HasSubstr;

double TranslationError(const SE3& a, const SE3& b) {
  return (a.translation() - b.translation()).norm();
}

class EveryMethod : public ::testing::TestWithParam<std::tuple<HandEyeMethod, HandEyeSetup>> {};

TEST_P(EveryMethod, RecoversExactStations) {
  const auto [method, setup] = GetParam();
  const bench::HandEyeSet rig = bench::SyntheticRig(setup, 8, 7);
  HandEyeOptions options;
  options.method = method;
  options.setup = setup;
  absl::StatusOr<HandEyeResult> result = CalibrateHandEye(rig.stations, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_LT(RotationDistanceDeg(result->transform.rotation(), rig.truth.rotation()), 1e-7);
  EXPECT_LT(TranslationError(result->transform, rig.truth), 1e-9);
  EXPECT_LT(RotationDistanceDeg(result->target.rotation(), rig.target.rotation()), 1e-7);
  EXPECT_LT(TranslationError(result->target, rig.target), 1e-9);
  EXPECT_EQ(result->motions_used, 28);
  ASSERT_EQ(result->residuals.size(), 8u);
  EXPECT_LT(result->residual_translation_m, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(
    HandEye, EveryMethod,
    ::testing::Combine(::testing::Values(HandEyeMethod::kTsaiLenz, HandEyeMethod::kParkMartin,
                                         HandEyeMethod::kDaniilidis),
                       ::testing::Values(HandEyeSetup::kEyeInHand, HandEyeSetup::kEyeToHand)));

// 200 stations: 19,900 motions, whose stacked rows the solvers fold block by block.
TEST(HandEye, ManyStationsAreSolvedExactlyInBlocks) {
  const bench::HandEyeSet rig = bench::SyntheticRig(HandEyeSetup::kEyeInHand, 200, 9);
  for (HandEyeMethod method :
       {HandEyeMethod::kTsaiLenz, HandEyeMethod::kParkMartin, HandEyeMethod::kDaniilidis}) {
    HandEyeOptions options;
    options.method = method;
    absl::StatusOr<HandEyeResult> result = CalibrateHandEye(rig.stations, options);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_GT(result->motions_used, 19800);  // a few pairs turn by under 1 deg
    EXPECT_LT((result->transform.Matrix() - rig.truth.Matrix()).cwiseAbs().maxCoeff(), 1e-9)
        << HandEyeMethodName(method);
  }
}

// OpenCV 4.6's Tsai, Horaud and Daniilidis fail on this set (OpenCV issue 24871).
TEST(HandEye, RecoversTheSyntheticGroundTruthWithEveryMethod) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("calib/handeye_synthetic_gt/poses.txt"));
  absl::StatusOr<bench::HandEyeSet> set = bench::LoadSyntheticGroundTruth(path);
  ASSERT_TRUE(set.ok()) << set.status();
  ASSERT_EQ(set->stations.size(), 4u);
  for (HandEyeMethod method :
       {HandEyeMethod::kTsaiLenz, HandEyeMethod::kParkMartin, HandEyeMethod::kDaniilidis}) {
    HandEyeOptions options;
    options.method = method;
    absl::StatusOr<HandEyeResult> result = CalibrateHandEye(set->stations, options);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_LT((result->transform.Matrix() - set->truth.Matrix()).cwiseAbs().maxCoeff(), 1e-9)
        << HandEyeMethodName(method);
  }
}

TEST(HandEye, NoisyStationsGiveResidualsOfTheNoise) {
  const bench::HandEyeSet rig =
      bench::SyntheticRig(HandEyeSetup::kEyeInHand, 12, 3, bench::RigNoise{0.2, 0.001});
  absl::StatusOr<HandEyeResult> result = CalibrateHandEye(rig.stations);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_LT(RotationDistanceDeg(result->transform.rotation(), rig.truth.rotation()), 0.5);
  EXPECT_LT(TranslationError(result->transform, rig.truth), 0.01);
  EXPECT_GT(result->residual_rotation_deg, 0.05);
  EXPECT_LT(result->residual_rotation_deg, 1.0);
}

TEST(HandEye, RefusesFewerThanThreeStations) {
  const bench::HandEyeSet rig = bench::SyntheticRig(HandEyeSetup::kEyeInHand, 2, 1);
  absl::StatusOr<HandEyeResult> result = CalibrateHandEye(rig.stations);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(result.status().message(), HasSubstr("at least 3 stations"));
}

TEST(HandEye, RefusesPureTranslations) {
  bench::HandEyeSet rig = bench::SyntheticRig(HandEyeSetup::kEyeInHand, 5, 2);
  for (HandEyeStation& s : rig.stations) {
    s.base_from_gripper = SE3(rig.stations[0].base_from_gripper.rotation(),
                              s.base_from_gripper.translation());
    s.camera_from_target = (s.base_from_gripper * rig.truth).Inverse() * rig.target;
  }
  absl::StatusOr<HandEyeResult> result = CalibrateHandEye(rig.stations);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(result.status().message(), HasSubstr("less than 1.0 deg"));
}

TEST(HandEye, RefusesRotationsAboutOneAxis) {
  bench::HandEyeSet rig = bench::SyntheticRig(HandEyeSetup::kEyeInHand, 5, 4);
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 3).normalized();
  for (size_t i = 0; i < rig.stations.size(); ++i) {
    HandEyeStation& s = rig.stations[i];
    s.base_from_gripper = SE3(ExpSO3(0.3 * static_cast<double>(i) * axis),
                              s.base_from_gripper.translation());
    s.camera_from_target = (s.base_from_gripper * rig.truth).Inverse() * rig.target;
  }
  absl::StatusOr<HandEyeResult> result = CalibrateHandEye(rig.stations);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(result.status().message(), HasSubstr("parallel"));
}

TEST(HandEye, NamesTheStationWhosePoseIsInverted) {
  bench::HandEyeSet rig = bench::SyntheticRig(HandEyeSetup::kEyeInHand, 6, 5);
  rig.stations[3].camera_from_target = rig.stations[3].camera_from_target.Inverse();
  absl::StatusOr<HandEyeResult> result = CalibrateHandEye(rig.stations);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(result.status().message()), HasSubstr("station 3 is in"));
}

TEST(HandEye, RefusesMatricesThatAreNotRotations) {
  bench::HandEyeSet rig = bench::SyntheticRig(HandEyeSetup::kEyeInHand, 4, 6);
  Eigen::Matrix3d scaled = 1.01 * rig.stations[1].base_from_gripper.rotation();
  rig.stations[1].base_from_gripper = SE3(scaled, Eigen::Vector3d::Zero());
  absl::StatusOr<HandEyeResult> result = CalibrateHandEye(rig.stations);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(result.status().message(), HasSubstr("station 1: base_from_gripper"));
}

}  // namespace
}  // namespace vision
