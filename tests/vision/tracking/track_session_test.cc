#include "vision/tracking/track_session.h"

#include <optional>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "tests/vision/tracking/rendered_box.h"

namespace vision {
namespace {

using testing_box::Box;
using testing_box::Camera;
using testing_box::CornerErrorPx;
using testing_box::kHeight;
using testing_box::kWidth;
using testing_box::LookAt;
using testing_box::Render;

constexpr double kDeg = M_PI / 180;

// A detector that answers the poses it is given, one a call (the last one repeated), and counts
// its calls.
struct ScriptedDetector {
  std::vector<std::optional<SE3>> answers;
  int calls = 0;
  PoseDetector AsDetector() {
    return [this](const cv::Mat&, const StopRequested&) -> absl::StatusOr<std::optional<SE3>> {
      const size_t i = std::min(static_cast<size_t>(calls), answers.size() - 1);
      ++calls;
      return answers[i];
    };
  }
};

// The detector runs on the first frame and on each of the confirm_frames after it, and a
// re-detection replaces the tracked pose only when the tracker matches more of the model there: a
// detection 16 mm off (beyond the tracker's reach: it settles 8 px off on that frame) does not
// replace an exact one. The rule on the edges is tested alone (the surface test off): the surface
// recorded at a pose 8 px off disagrees once the tracker moves onto the right one.
TEST(TrackSessionTest, ConfirmsADetectionOnTheNextFramesAndKeepsTheBetterPose) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const cv::Mat frame = Render(box, camera, truth);
  const SE3 off = SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.016, 0, 0)) * truth;
  for (const bool off_first : {true, false}) {
    ScriptedDetector detector{off_first ? std::vector<std::optional<SE3>>{off}
                                        : std::vector<std::optional<SE3>>{truth, off}};
    TrackSessionOptions options;
    options.confirm_frames = 3;
    EdgeTrackerOptions edges_only;
    edges_only.min_surface_agreement = 0;
    TrackSession session(EdgeTracker(box, camera, edges_only), detector.AsDetector(), std::nullopt,
                         options);
    for (int i = 0; i < 6; ++i) {
      absl::StatusOr<TrackStep> step = session.Step(frame);
      ASSERT_TRUE(step.ok()) << step.status();
      ASSERT_EQ(step->state, TrackState::kTracking) << "frame " << i;
      EXPECT_EQ(step->detected, i <= 3) << "frame " << i;
      const double error = CornerErrorPx(box, camera, step->pose, truth);
      if (off_first && i == 0) {
        EXPECT_GT(error, 5);
      } else if (!off_first) {
        EXPECT_LT(error, 0.5) << "frame " << i;
      }
    }
    EXPECT_EQ(detector.calls, 4);  // the first frame and the 3 that confirm it
  }
}

TEST(TrackSessionTest, WithoutConfirmationTheDetectorRunsOnce) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  ScriptedDetector detector{{truth}};
  TrackSessionOptions options;
  options.confirm_frames = 0;
  TrackSession session(EdgeTracker(box, camera), detector.AsDetector(), std::nullopt, options);
  const cv::Mat frame = Render(box, camera, truth);
  for (int i = 0; i < 3; ++i) {
    absl::StatusOr<TrackStep> step = session.Step(frame);
    ASSERT_TRUE(step.ok()) << step.status();
    EXPECT_EQ(step->state, TrackState::kTracking);
  }
  EXPECT_EQ(detector.calls, 1);
}

TEST(TrackSessionTest, ABlankFrameLosesTheObjectAndTheNextDetectionFindsIt) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  ScriptedDetector detector{{std::nullopt, truth}};
  TrackSessionOptions options;
  options.confirm_frames = 0;
  TrackSession session(EdgeTracker(box, camera), detector.AsDetector(),
                       truth * SE3::Exp((Vector6d() << 0, 0, 0, 0, kDeg, 0).finished()), options);
  const cv::Mat frame = Render(box, camera, truth);
  const cv::Mat blank(kHeight, kWidth, CV_8UC1, cv::Scalar(128));
  absl::StatusOr<TrackStep> step = session.Step(frame);
  ASSERT_TRUE(step.ok());
  EXPECT_EQ(step->state, TrackState::kTracking);
  EXPECT_FALSE(step->detected);  // the given pose held
  step = session.Step(blank);
  ASSERT_TRUE(step.ok());
  EXPECT_EQ(step->state, TrackState::kLost);
  step = session.Step(blank);  // the detector finds nothing
  ASSERT_TRUE(step.ok());
  EXPECT_TRUE(step->detected);
  EXPECT_EQ(step->state, TrackState::kLost);
  step = session.Step(frame);
  ASSERT_TRUE(step.ok());
  EXPECT_TRUE(step->detected);
  EXPECT_EQ(step->state, TrackState::kTracking);
  EXPECT_LT(CornerErrorPx(box, camera, step->pose, truth), 0.5);
}

}  // namespace
}  // namespace vision
