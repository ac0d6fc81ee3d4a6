#include "vision/tracking/track_session.h"

#include <atomic>
#include <chrono>
#include <future>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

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
// detection 16 mm off (beyond the reach of a tracker without the refining search, which settles
// 8 px off on that frame; with it the frame itself corrects this detection) does not replace an
// exact one. The rule on the edges is tested alone (the surface test off): the surface recorded at
// a pose 8 px off disagrees once the tracker moves onto the right one.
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
    edges_only.refine_search_px = 0;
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

// Something busy close to the lens filling the frame: seeded noise, lightly blurred. Its edges hold
// many of a model's control points wherever it lies (45-56 % of the teabox's, docs/results.md).
cv::Mat BusyOccluder() {
  cv::Mat occluder(kHeight, kWidth, CV_8UC1);
  cv::RNG rng(7);
  rng.fill(occluder, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(occluder, occluder, cv::Size(5, 5), 1.5);
  return occluder;
}

// A re-detection that is not taken leaves the tracker's surface recording alone: the next frame,
// filled by a busy occluder whose edges hold the model's control points, is lost, not recorded as
// the object's surface and reported tracked.
TEST(TrackSessionTest, ARejectedDetectionKeepsTheSurfaceThatLosesAnOccluder) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const SE3 off = SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.016, 0, 0)) * truth;
  const cv::Mat occluder = BusyOccluder();
  ScriptedDetector detector{{off}};
  TrackSessionOptions options;
  options.redetect_period_frames = 1;
  options.confirm_frames = 0;
  TrackSession session(EdgeTracker(box, camera), detector.AsDetector(), truth, options);
  const cv::Mat frame = Render(box, camera, truth, /*textured=*/true);
  for (int i = 0; i < 3; ++i) {
    absl::StatusOr<TrackStep> step = session.Step(frame);
    ASSERT_TRUE(step.ok()) << step.status();
    ASSERT_EQ(step->state, TrackState::kTracking);
    EXPECT_LT(CornerErrorPx(box, camera, step->pose, truth), 0.5) << "frame " << i;
  }
  ASSERT_GE(detector.calls, 2);  // rejected re-detections
  absl::StatusOr<TrackStep> step = session.Step(occluder);
  ASSERT_TRUE(step.ok()) << step.status();
  EXPECT_EQ(step->state, TrackState::kLost);
}

// An object uncovered where it was hidden is tracked again at once, with no detection (this
// detector never finds it): the surface recorded before the loss is seen again. The occluder's
// frames stay lost, however many.
TEST(TrackSessionTest, AnObjectUncoveredWhereItWasIsReacquiredWithoutDetection) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const cv::Mat occluder = BusyOccluder();
  const SE3 moved = SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.002, 0.001, 0)) * truth;
  for (const bool background : {false, true}) {
    ScriptedDetector detector{{std::nullopt}};
    TrackSessionOptions options;
    options.background_detection = background;
    TrackSession session(EdgeTracker(box, camera), detector.AsDetector(), truth, options);
    absl::StatusOr<TrackStep> step = session.Step(Render(box, camera, truth, /*textured=*/true));
    ASSERT_TRUE(step.ok()) << step.status();
    ASSERT_EQ(step->state, TrackState::kTracking);
    for (int i = 0; i < 5; ++i) {
      step = session.Step(occluder);
      ASSERT_TRUE(step.ok()) << step.status();
      EXPECT_EQ(step->state, TrackState::kLost) << "occluded frame " << i;
    }
    step = session.Step(Render(box, camera, moved, /*textured=*/true));
    ASSERT_TRUE(step.ok()) << step.status();
    ASSERT_EQ(step->state, TrackState::kTracking) << "background " << background;
    // In the background a detection that found nothing may have ended meanwhile.
    if (!background) {
      EXPECT_FALSE(step->detected);
    }
    EXPECT_LT(CornerErrorPx(box, camera, step->pose, moved), 0.5);
  }
}

// A detection starts tracking only when the model's edges fit it well: in a box 1 cm deeper than
// the model the tracker, started at the detected pose, matches most edges but at a robust RMS of
// about 2 px (a real box, 0.05 px), the kind of fit a detection of a partly hidden object gets
// from the occluder's edges. The same detection is taken with the limit raised.
TEST(TrackSessionTest, ADetectionTheEdgesFitOnlyPoorlyDoesNotStartTracking) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const cv::Mat deeper = Render(Box(0.12, 0.08, 0.07), camera, truth);
  for (const double limit : {1.0, 3.0}) {
    ScriptedDetector detector{{truth}};
    TrackSessionOptions options;
    options.max_acquisition_residual_px = limit;
    TrackSession session(EdgeTracker(box, camera), detector.AsDetector(), std::nullopt, options);
    absl::StatusOr<TrackStep> step = session.Step(deeper);
    ASSERT_TRUE(step.ok()) << step.status();
    EXPECT_TRUE(step->detected);
    if (limit == 1.0) {
      EXPECT_EQ(step->state, TrackState::kInitializing);
    } else {
      ASSERT_EQ(step->state, TrackState::kTracking);
      EXPECT_GT(step->residual_px, 1.0);
    }
  }
  ScriptedDetector detector{{truth}};
  TrackSession session(EdgeTracker(box, camera), detector.AsDetector(), std::nullopt);
  absl::StatusOr<TrackStep> step = session.Step(Render(box, camera, truth));
  ASSERT_TRUE(step.ok()) << step.status();
  EXPECT_EQ(step->state, TrackState::kTracking);
  EXPECT_LT(step->residual_px, 0.5);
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

// A frame after a dropped one, the box 21 px from where it was, is tracked from a coarser level
// first when the session is told of the drop (and extra_levels_after_drop is on); otherwise it is
// lost. The detector finds nothing, so only the tracker can hold the box.
TEST(TrackSessionTest, AFrameAfterADropIsSearchedFarther) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 last = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const SE3 moved = SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.014, -0.007, 0)) * last;
  TrackSessionOptions not_used;
  not_used.extra_levels_after_drop = 0;
  for (const auto& [dropped, options] : std::vector<std::pair<int, TrackSessionOptions>>{
           {0, {}}, {1, not_used}, {1, {}}}) {
    ScriptedDetector nothing{{std::nullopt}};
    TrackSession session(EdgeTracker(box, camera), nothing.AsDetector(), last, options);
    ASSERT_EQ(session.Step(Render(box, camera, last))->state, TrackState::kTracking);
    absl::StatusOr<TrackStep> step = session.Step(Render(box, camera, moved), {}, dropped);
    ASSERT_TRUE(step.ok()) << step.status();
    if (dropped == 1 && options.extra_levels_after_drop == 1) {
      ASSERT_EQ(step->state, TrackState::kTracking);
      EXPECT_LT(CornerErrorPx(box, camera, step->pose, moved), 0.5);
    } else {
      EXPECT_EQ(step->state, TrackState::kLost);
    }
  }
  ScriptedDetector nothing{{std::nullopt}};
  TrackSession session(EdgeTracker(box, camera), nothing.AsDetector(), last);
  EXPECT_EQ(session.Step(Render(box, camera, last), {}, -1).status().code(),
            absl::StatusCode::kInvalidArgument);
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

// A detector that holds each call until `release` is set (or the session asks it to stop), then
// answers `answer`.
struct HeldDetector {
  std::optional<SE3> answer;
  std::atomic<bool> release{false};
  std::atomic<int> calls{0};
  std::atomic<bool> stopped{false};
  // Waits (at most 10 s) until the detector has been called `n` times.
  void AwaitCalls(int n) const {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (calls < n && std::chrono::steady_clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  PoseDetector AsDetector() {
    return [this](const cv::Mat&, const StopRequested& stop) -> absl::StatusOr<std::optional<SE3>> {
      ++calls;
      while (!release) {
        if (stop()) {
          stopped = true;
          return absl::CancelledError("stopped");
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      return answer;
    };
  }
};

// Detections beside the tracking, a detection's pose taken without confirmation.
TrackSessionOptions InBackgroundUnconfirmed() {
  TrackSessionOptions options;
  options.background_detection = true;
  options.confirm_frames = 0;
  return options;
}

// In the background, a detection does not hold the frames: they are answered (not tracked) while
// it runs, and its pose is tracked on the first frame after it ends.
TEST(TrackSessionTest, ABackgroundDetectionDoesNotHoldTheFrames) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  HeldDetector detector;
  detector.answer = truth;
  TrackSession session(EdgeTracker(box, camera), detector.AsDetector(), std::nullopt,
                       InBackgroundUnconfirmed());
  const cv::Mat frame = Render(box, camera, truth);
  for (int i = 0; i < 5; ++i) {
    absl::StatusOr<TrackStep> step = session.Step(frame);
    ASSERT_TRUE(step.ok()) << step.status();
    EXPECT_EQ(step->state, TrackState::kInitializing);
    EXPECT_FALSE(step->detected);
  }
  detector.AwaitCalls(1);
  EXPECT_EQ(detector.calls, 1);  // one detection at a time
  detector.release = true;
  absl::StatusOr<TrackStep> step;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  do {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    step = session.Step(frame);
    ASSERT_TRUE(step.ok()) << step.status();
  } while (step->state != TrackState::kTracking && std::chrono::steady_clock::now() < give_up);
  ASSERT_EQ(step->state, TrackState::kTracking);
  EXPECT_TRUE(step->detected);
  EXPECT_LT(CornerErrorPx(box, camera, step->pose, truth), 0.5);
  step = session.Step(frame);
  ASSERT_TRUE(step.ok());
  EXPECT_EQ(step->state, TrackState::kTracking);
  EXPECT_FALSE(step->detected);
  EXPECT_EQ(detector.calls, 1);
}

// A background detection's pose is carried from its frame through the frames since to the frame
// it ends on: the box moves 4 times its search range meanwhile and is tracked there all the same.
// With a hidden frame among them the detection counts as none.
TEST(TrackSessionTest, ABackgroundDetectionIsCarriedToTheFrameItEndsOn) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 start = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  std::vector<SE3> poses;
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 7; ++k) {
    poses.push_back(SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.012 * k, 0, 0)) * start);
    frames.push_back(Render(box, camera, poses.back()));
  }
  ASSERT_GT(CornerErrorPx(box, camera, poses.front(), poses.back()), 4 * 12);
  const cv::Mat blank(kHeight, kWidth, CV_8UC1, cv::Scalar(128));
  for (const bool hidden : {false, true}) {
    HeldDetector detector;
    detector.answer = poses.front();
    TrackSession session(EdgeTracker(box, camera), detector.AsDetector(), std::nullopt,
                         InBackgroundUnconfirmed());
    for (int k = 0; k + 1 < static_cast<int>(frames.size()); ++k) {
      absl::StatusOr<TrackStep> step = session.Step(hidden && k == 3 ? blank : frames[k]);
      ASSERT_TRUE(step.ok()) << step.status();
      EXPECT_EQ(step->state, TrackState::kInitializing);
      if (k == 0) detector.AwaitCalls(1);
    }
    detector.release = true;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    absl::StatusOr<TrackStep> step;
    do {
      step = session.Step(frames.back());
      ASSERT_TRUE(step.ok()) << step.status();
    } while (!step->detected && std::chrono::steady_clock::now() < give_up);
    ASSERT_TRUE(step->detected);
    if (hidden) {
      EXPECT_EQ(step->state, TrackState::kInitializing);
    } else {
      ASSERT_EQ(step->state, TrackState::kTracking);
      EXPECT_LT(CornerErrorPx(box, camera, step->pose, poses.back()), 0.5);
    }
  }
}

// Frames dropped while a background detection runs: the box moves 21 px between the frames the
// session sees, and the detection's pose is carried through them only when the session is told
// of the drops (each such frame searched from a coarser level first).
TEST(TrackSessionTest, ABackgroundDetectionIsCarriedThroughDroppedFrames) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 start = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  std::vector<SE3> poses;
  std::vector<cv::Mat> frames;  // every other frame of the camera's
  for (int k = 0; k < 5; ++k) {
    poses.push_back(
        SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.014 * k, -0.007 * k, 0)) * start);
    frames.push_back(Render(box, camera, poses.back()));
  }
  ASSERT_GT(CornerErrorPx(box, camera, poses[0], poses[1]), 20);
  for (const bool told : {false, true}) {
    HeldDetector detector;
    detector.answer = poses.front();
    TrackSession session(EdgeTracker(box, camera), detector.AsDetector(), std::nullopt,
                         InBackgroundUnconfirmed());
    const int dropped = told ? 1 : 0;
    for (int k = 0; k + 1 < static_cast<int>(frames.size()); ++k) {
      absl::StatusOr<TrackStep> step = session.Step(frames[k], {}, k > 0 ? dropped : 0);
      ASSERT_TRUE(step.ok()) << step.status();
      EXPECT_EQ(step->state, TrackState::kInitializing);
      if (k == 0) detector.AwaitCalls(1);
    }
    detector.release = true;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    absl::StatusOr<TrackStep> step = session.Step(frames.back(), {}, dropped);
    while (step.ok() && !step->detected && std::chrono::steady_clock::now() < give_up) {
      step = session.Step(frames.back());
    }
    ASSERT_TRUE(step.ok()) << step.status();
    ASSERT_TRUE(step->detected);
    if (told) {
      ASSERT_EQ(step->state, TrackState::kTracking);
      EXPECT_LT(CornerErrorPx(box, camera, step->pose, poses.back()), 0.5);
    } else {
      EXPECT_EQ(step->state, TrackState::kInitializing);
    }
  }
}

// While tracking, a loss starts a background detection at once; the frames after keep being
// answered LOST until it ends, and a session that ends first stops it.
TEST(TrackSessionTest, ALossStartsABackgroundDetectionThatTheSessionsEndStops) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  HeldDetector detector;
  TrackSessionOptions options;
  options.background_detection = true;
  {
    TrackSession session(EdgeTracker(box, camera), detector.AsDetector(), truth, options);
    const cv::Mat frame = Render(box, camera, truth);
    const cv::Mat blank(kHeight, kWidth, CV_8UC1, cv::Scalar(128));
    absl::StatusOr<TrackStep> step = session.Step(frame);
    ASSERT_TRUE(step.ok());
    EXPECT_EQ(step->state, TrackState::kTracking);
    for (int i = 0; i < 3; ++i) {
      step = session.Step(blank);
      ASSERT_TRUE(step.ok());
      EXPECT_EQ(step->state, TrackState::kLost);
    }
    // The given pose needed no detection, so the one held is the loss's.
    detector.AwaitCalls(1);
    EXPECT_EQ(detector.calls, 1);
    EXPECT_FALSE(detector.stopped);
  }
  EXPECT_TRUE(detector.stopped);
}

}  // namespace
}  // namespace vision
