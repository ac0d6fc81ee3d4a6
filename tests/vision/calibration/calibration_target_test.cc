#include "vision/calibration/calibration_target.h"

#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/test_data.h"

namespace vision {
namespace {

using ::testing::HasSubstr;

PinholeCamera Camera() {
  return *PinholeCamera::Create(600, 600, 319.5, 239.5, {}, 640, 480);
}

// A camera_from_target tilted by 25 deg, 0.5 m away, the target's centre near the optical axis.
SE3 TiltedPose(const Eigen::Vector3d& centre) {
  const Eigen::Matrix3d r = ExpSO3(Eigen::Vector3d(0.35, -0.25, 0.2));
  return SE3(r, Eigen::Vector3d(0.01, -0.02, 0.5) - r * centre);
}

// Renders a flat picture of the target (`texture`, `metres_per_pixel` a texel, the target frame's
// origin at texel `origin`) as the camera sees it at `pose`, on white.
cv::Mat Render(const cv::Mat& texture, double metres_per_pixel, cv::Point2d origin,
               const SE3& pose) {
  const PinholeCamera camera = Camera();
  std::vector<cv::Point2f> from, to;
  for (const cv::Point2d texel : {cv::Point2d(0, 0), cv::Point2d(texture.cols - 1, 0),
                                  cv::Point2d(texture.cols - 1, texture.rows - 1),
                                  cv::Point2d(0, texture.rows - 1)}) {
    const Eigen::Vector3d p((texel.x - origin.x) * metres_per_pixel,
                            (texel.y - origin.y) * metres_per_pixel, 0);
    const Eigen::Vector2d pixel = camera.Project(pose * p);
    from.emplace_back(texel);
    to.emplace_back(pixel.x(), pixel.y());
  }
  cv::Mat image;
  cv::warpPerspective(texture, image, cv::getPerspectiveTransform(from, to), cv::Size(640, 480),
                      cv::INTER_AREA, cv::BORDER_CONSTANT, cv::Scalar(255));
  return image;
}

TEST(FindTargetPose, ChessboardPoseFromARenderedBoard) {
  // 10 x 7 squares of 40 texels (9 x 6 inner corners), 2.5 cm squares, a white margin.
  constexpr int kSquare = 40, kMargin = 40;
  cv::Mat board(7 * kSquare + 2 * kMargin, 10 * kSquare + 2 * kMargin, CV_8UC1, cv::Scalar(255));
  for (int r = 0; r < 7; ++r) {
    for (int c = 0; c < 10; ++c) {
      if ((r + c) % 2 == 0) {
        board(cv::Rect(kMargin + c * kSquare, kMargin + r * kSquare, kSquare, kSquare)) = 0;
      }
    }
  }
  const double m_per_texel = 0.025 / kSquare;
  // The first inner corner: one square in from the board's top-left, minus half a texel (texel
  // centres are integers).
  const cv::Point2d origin(kMargin + kSquare - 0.5, kMargin + kSquare - 0.5);
  const SE3 truth = TiltedPose(Eigen::Vector3d(4 * 0.025, 2.5 * 0.025, 0));
  const cv::Mat image = Render(board, m_per_texel, origin, truth);

  absl::StatusOr<TargetObservation> seen =
      FindTargetPose(image, Camera(), ChessboardTarget{9, 6, 0.025});
  ASSERT_TRUE(seen.ok()) << seen.status();
  EXPECT_EQ(seen->points, 54);
  EXPECT_LT(seen->rms_px, 0.3);
  // The board looks the same turned by 180 deg; either labelling is one of these two poses.
  const SE3 flipped =
      truth * SE3(ExpSO3(Eigen::Vector3d(0, 0, M_PI)), Eigen::Vector3d(8 * 0.025, 5 * 0.025, 0));
  const SE3& expected =
      RotationDistanceDeg(seen->camera_from_target.rotation(), truth.rotation()) < 90 ? truth
                                                                                      : flipped;
  EXPECT_LT(RotationDistanceDeg(seen->camera_from_target.rotation(), expected.rotation()), 0.3);
  EXPECT_LT((seen->camera_from_target.translation() - expected.translation()).norm(), 0.001);
}

TEST(FindTargetPose, AprilTagPoseFromARenderedTag) {
  cv::Mat tag;
  cv::aruco::drawMarker(cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11), 7,
                        240, tag);
  cv::Mat sheet(400, 400, CV_8UC1, cv::Scalar(255));
  tag.copyTo(sheet(cv::Rect(80, 80, 240, 240)));
  const double size_m = 0.048;
  const SE3 truth = TiltedPose(Eigen::Vector3d::Zero());
  const cv::Mat image = Render(sheet, size_m / 240, cv::Point2d(199.5, 199.5), truth);

  for (int id : {7, -1}) {
    absl::StatusOr<TargetObservation> seen =
        FindTargetPose(image, Camera(), AprilTagTarget{size_m, id});
    ASSERT_TRUE(seen.ok()) << seen.status();
    EXPECT_LT(RotationDistanceDeg(seen->camera_from_target.rotation(), truth.rotation()), 1.0);
    // 1 % of the distance: aruco's corners on a 57-pixel tag are good to ~0.2 px.
    EXPECT_LT((seen->camera_from_target.translation() - truth.translation()).norm(), 0.005);
  }
  absl::StatusOr<TargetObservation> other =
      FindTargetPose(image, Camera(), AprilTagTarget{size_m, 8});
  EXPECT_EQ(other.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(other.status().message(), HasSubstr("id 8"));
}

TEST(FindTargetPose, NoBoardIsNotFound) {
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  absl::StatusOr<TargetObservation> seen =
      FindTargetPose(blank, Camera(), ChessboardTarget{9, 6, 0.025});
  EXPECT_EQ(seen.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(seen.status().message(), HasSubstr("9x6"));
}

TEST(CheckCalibrationTarget, RefusesBadTargets) {
  EXPECT_FALSE(CheckCalibrationTarget(ChessboardTarget{1, 6, 0.02}).ok());
  EXPECT_FALSE(CheckCalibrationTarget(ChessboardTarget{7, 7, 0.02}).ok());
  EXPECT_FALSE(CheckCalibrationTarget(ChessboardTarget{9, 6, 0}).ok());
  EXPECT_FALSE(CheckCalibrationTarget(ChessboardTarget{9, 6, NAN}).ok());
  EXPECT_FALSE(CheckCalibrationTarget(ChessboardTarget{900, 6, 0.02}).ok());
  EXPECT_FALSE(CheckCalibrationTarget(AprilTagTarget{-0.1, 0}).ok());
  EXPECT_FALSE(CheckCalibrationTarget(AprilTagTarget{0.05, 587}).ok());
  EXPECT_TRUE(CheckCalibrationTarget(AprilTagTarget{0.05, 0}).ok());
  EXPECT_TRUE(CheckCalibrationTarget(ChessboardTarget{9, 6, 0.0236}).ok());
}

TEST(FindTargetPose, RefusesAColourImage) {
  const cv::Mat colour(480, 640, CV_8UC3, cv::Scalar(1, 2, 3));
  EXPECT_EQ(FindTargetPose(colour, Camera(), ChessboardTarget{9, 6, 0.025}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vision
