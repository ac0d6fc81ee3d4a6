#include "bench/track_scenes.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bench/track_rapid.h"
#include "tests/test_data.h"

namespace bench {
namespace {

const Eigen::Vector3d kTeaboxCentre(0.0825, 0.034, -0.04);

TrackSceneOptions Options(TrackCondition condition, int frames, uint64_t seed = 7) {
  TrackSceneOptions options;
  options.condition = condition;
  options.frames = frames;
  options.seed = seed;
  return options;
}

TrackSequence Render(const TrackSceneOptions& options) {
  auto sequence = RenderTrackSequence(options);
  EXPECT_TRUE(sequence.ok()) << sequence.status();
  return *std::move(sequence);
}

// Pixels where the box changes the frame: the same options rendered with and without it, noise 0.
cv::Mat BoxPixels(const cv::Mat& with, const cv::Mat& without) {
  cv::Mat diff;
  cv::absdiff(with, without, diff);
  return diff > 0;
}

// Convex hull of the projected vertices, as image points.
std::vector<cv::Point2d> Hull(const TrackSequence& seq, int frame) {
  std::vector<cv::Point2f> projected;
  for (const Eigen::Vector3d& p : seq.model.points) {
    const Eigen::Vector2d q = seq.camera.Project(seq.gt_poses[frame] * p);
    projected.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()));
  }
  std::vector<cv::Point2f> hull;
  cv::convexHull(projected, hull);
  return std::vector<cv::Point2d>(hull.begin(), hull.end());
}

double MeanVertexErrorPx(const TrackSequence& seq, const vision::SE3& pose, int frame) {
  double sum = 0;
  for (const Eigen::Vector3d& p : seq.model.points) {
    sum += (seq.camera.Project(pose * p) - seq.camera.Project(seq.gt_poses[frame] * p)).norm();
  }
  return sum / seq.model.points.size();
}

TEST(TrackScenesTest, NamesEveryCondition) {
  std::vector<std::string> names;
  for (TrackCondition c : kAllTrackConditions) names.emplace_back(TrackConditionName(c));
  EXPECT_EQ(names, (std::vector<std::string>{"smooth", "fast_motion", "motion_blur", "illumination",
                                             "partial_occlusion", "full_occlusion"}));
}

TEST(TrackScenesTest, TeaboxModelIsTheDatasetsCao) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("tracking/teabox_blender/model/teabox.cao"));
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  auto cao = vision::ParseCao(text.str());
  ASSERT_TRUE(cao.ok()) << cao.status();
  const vision::CadModel ours = TeaboxModel();
  ASSERT_EQ(ours.points.size(), cao->points.size());
  for (size_t i = 0; i < ours.points.size(); ++i) {
    EXPECT_LT((ours.points[i] - cao->points[i]).norm(), 1e-12) << i;
  }
  EXPECT_EQ(ours.faces, cao->faces);
}

TEST(TrackScenesTest, BoxEdgesLieWhereTheGroundTruthProjectsThem) {
  TrackSceneOptions options = Options(TrackCondition::kFastMotion, 40);
  options.noise_sigma = 0;
  const TrackSequence seq = Render(options);
  options.render_object = false;
  const TrackSequence empty = Render(options);
  for (int frame : {0, 13, 27, 39}) {
    const cv::Mat box = BoxPixels(seq.frames[frame], empty.frames[frame]);
    const std::vector<cv::Point2d> hull = Hull(seq, frame);
    // Area: the changed pixels are the projected outline's (within its anti-aliased rim).
    std::vector<cv::Point> hull_px;
    for (const cv::Point2d& p : hull) hull_px.emplace_back(cvRound(p.x * 16), cvRound(p.y * 16));
    cv::Mat expected(box.size(), CV_8U, cv::Scalar(0));
    cv::fillConvexPoly(expected, hull_px, cv::Scalar(255), cv::LINE_8, 4);
    const double overlap = cv::countNonZero(box & expected);
    const double united = cv::countNonZero(box | expected);
    EXPECT_GT(overlap / united, 0.97) << "frame " << frame;

    // Edge step: 1.5 px outside every outline edge nothing changed, 1.5 px inside the box shows.
    cv::Point2d mean(0, 0);
    for (const cv::Point2d& p : hull) mean += p / static_cast<double>(hull.size());
    int inside_changed = 0, samples = 0;
    for (size_t e = 0; e < hull.size(); ++e) {
      const cv::Point2d a = hull[e], b = hull[(e + 1) % hull.size()];
      const cv::Point2d along = (b - a) / cv::norm(b - a);
      cv::Point2d out(along.y, -along.x);
      if (out.dot((a + b) / 2 - mean) < 0) out = -out;
      for (double f = 0.15; f <= 0.851; f += 0.05) {
        const cv::Point2d p = a + f * (b - a);
        const cv::Point outside(cvRound(p.x + 1.5 * out.x), cvRound(p.y + 1.5 * out.y));
        const cv::Point inside(cvRound(p.x - 1.5 * out.x), cvRound(p.y - 1.5 * out.y));
        ++samples;
        EXPECT_EQ(box.at<uchar>(outside), 0) << "frame " << frame << " edge " << e << " at " << f;
        if (box.at<uchar>(inside)) ++inside_changed;
      }
    }
    EXPECT_GE(inside_changed, 0.95 * samples) << "frame " << frame;
    // Corners: 2.5 px beyond each projected corner, nothing changed.
    for (const cv::Point2d& p : hull) {
      const cv::Point2d away = (p - mean) / cv::norm(p - mean);
      EXPECT_EQ(box.at<uchar>(cv::Point(cvRound(p.x + 2.5 * away.x), cvRound(p.y + 2.5 * away.y))),
                0);
    }
  }
}

TEST(TrackScenesTest, FrontFaceImageIsWhatTheFrameShows) {
  TrackSceneOptions options = Options(TrackCondition::kSmooth, 1);
  options.noise_sigma = 0;
  const TrackSequence seq = Render(options);
  ASSERT_EQ(seq.face_image.cols, 330);
  ASSERT_EQ(seq.face_image.rows, 160);
  EXPECT_EQ(seq.face_corners[0], Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(seq.face_corners[1], Eigen::Vector3d(0.165, 0, 0));
  EXPECT_EQ(seq.face_corners[2], Eigen::Vector3d(0.165, 0, -0.08));
  EXPECT_EQ(seq.face_corners[3], Eigen::Vector3d(0, 0, -0.08));
  // Rectify the front face out of frame 0 through its corners' projections and compare.
  const cv::Point2f model[4] = {{-0.5f, -0.5f}, {329.5f, -0.5f}, {329.5f, 159.5f}, {-0.5f, 159.5f}};
  cv::Point2f image[4];
  for (int c = 0; c < 4; ++c) {
    const Eigen::Vector2d q = seq.camera.Project(seq.gt_poses[0] * seq.face_corners[c]);
    image[c] = cv::Point2f(static_cast<float>(q.x()), static_cast<float>(q.y()));
  }
  const cv::Mat h = cv::getPerspectiveTransform(model, image);
  cv::Mat rectified;
  cv::warpPerspective(seq.frames[0], rectified, h, seq.face_image.size(),
                      cv::INTER_LINEAR | cv::WARP_INVERSE_MAP);
  // Shading scales the face's brightness and the frame is a minified view: correlate, on a
  // slightly blurred face image, away from the border.
  cv::Mat reference;
  cv::GaussianBlur(seq.face_image, reference, cv::Size(0, 0), 1.0);
  const cv::Rect inner(10, 10, 310, 140);
  cv::Mat score;
  cv::matchTemplate(rectified(inner), reference(inner), score, cv::TM_CCOEFF_NORMED);
  EXPECT_GT(score.at<float>(0, 0), 0.8);
  // A mirrored face image would not match.
  cv::Mat mirrored;
  cv::flip(reference, mirrored, 1);
  cv::matchTemplate(rectified(inner), mirrored(inner), score, cv::TM_CCOEFF_NORMED);
  EXPECT_LT(score.at<float>(0, 0), 0.5);
}

TEST(TrackScenesTest, SameSeedSameFrames) {
  TrackSceneOptions options = Options(TrackCondition::kPartialOcclusion, 12);
  options.keep_color = true;
  const TrackSequence a = Render(options);
  const TrackSequence b = Render(options);
  options.seed += 1;
  const TrackSequence c = Render(options);
  ASSERT_EQ(a.frames.size(), 12u);
  ASSERT_EQ(a.color_frames.size(), 12u);
  for (size_t i = 0; i < a.frames.size(); ++i) {
    EXPECT_EQ(cv::norm(a.frames[i], b.frames[i], cv::NORM_INF), 0) << i;
    EXPECT_EQ(cv::norm(a.color_frames[i], b.color_frames[i], cv::NORM_INF), 0) << i;
    EXPECT_EQ(a.gt_poses[i].Matrix(), b.gt_poses[i].Matrix());
    EXPECT_GT(cv::norm(a.frames[i], c.frames[i], cv::NORM_L1), 0) << i;
  }
}

TEST(TrackScenesTest, MotionMatchesItsCondition) {
  struct Expect {
    TrackCondition condition;
    double min_deg, max_deg, min_cm, max_cm;
  };
  for (const Expect& e : {Expect{TrackCondition::kSmooth, 0.3, 1.2, 0.05, 0.3},
                          Expect{TrackCondition::kFastMotion, 3, 5, 1, 2},
                          Expect{TrackCondition::kMotionBlur, 1.5, 2.5, 0.4, 0.9}}) {
    for (uint64_t seed : {1, 2, 3}) {
      // Poses do not depend on the pixels: render them coarsely, for speed.
      TrackSceneOptions options = Options(e.condition, 80, seed);
      options.supersample = 1;
      options.texture_px_per_m = 300;
      const TrackSequence seq = Render(options);
      double deg = 0, cm = 0;
      for (int i = 1; i < 80; ++i) {
        deg +=
            vision::RotationDistanceDeg(seq.gt_poses[i - 1].rotation(), seq.gt_poses[i].rotation());
        cm += 100 * (seq.gt_poses[i] * kTeaboxCentre - seq.gt_poses[i - 1] * kTeaboxCentre).norm();
        for (const Eigen::Vector3d& p : seq.model.points) {
          const Eigen::Vector2d q = seq.camera.Project(seq.gt_poses[i] * p);
          EXPECT_TRUE(q.x() > 0 && q.x() < 639 && q.y() > 0 && q.y() < 479)
              << seq.name << " frame " << i << " leaves the image";
        }
      }
      EXPECT_GE(deg / 79, e.min_deg) << seq.name;
      EXPECT_LE(deg / 79, e.max_deg) << seq.name;
      EXPECT_GE(cm / 79, e.min_cm) << seq.name;
      EXPECT_LE(cm / 79, e.max_cm) << seq.name;
    }
  }
}

TEST(TrackScenesTest, FullOcclusionHidesTheWholeBoxThenShowsItWhereItWouldBe) {
  TrackSceneOptions options = Options(TrackCondition::kFullOcclusion, 60);
  options.noise_sigma = 0;
  const TrackSequence seq = Render(options);
  options.render_object = false;
  const TrackSequence empty = Render(options);
  std::vector<int> hidden;
  for (int i = 0; i < 60; ++i) {
    if (!seq.object_visible[i]) hidden.push_back(i);
  }
  ASSERT_EQ(hidden.size(), 10u);
  EXPECT_EQ(hidden.front(), 25);
  EXPECT_EQ(hidden.back(), 34);
  for (int i : hidden) {
    EXPECT_EQ(seq.visible_fraction[i], 0);
    EXPECT_EQ(cv::countNonZero(BoxPixels(seq.frames[i], empty.frames[i])), 0) << i;
  }
  // Sliding in and out, the box is partly seen; well before and after, wholly.
  EXPECT_GT(seq.visible_fraction[23], 0);
  EXPECT_LT(seq.visible_fraction[23], 1);
  EXPECT_EQ(seq.visible_fraction[10], 1);
  EXPECT_EQ(seq.visible_fraction[50], 1);
  const cv::Mat after = BoxPixels(seq.frames[50], empty.frames[50]);
  std::vector<cv::Point> hull_px;
  for (const cv::Point2d& p : Hull(seq, 50)) hull_px.emplace_back(cvRound(p.x), cvRound(p.y));
  cv::Mat expected(after.size(), CV_8U, cv::Scalar(0));
  cv::fillConvexPoly(expected, hull_px, cv::Scalar(255));
  EXPECT_GT(
      static_cast<double>(cv::countNonZero(after & expected)) / cv::countNonZero(after | expected),
      0.95);
}

TEST(TrackScenesTest, PartialOcclusionCoversAboutAThird) {
  const TrackSequence seq = Render(Options(TrackCondition::kPartialOcclusion, 40));
  double mean = 0;
  for (int i = 0; i < 40; ++i) {
    EXPECT_TRUE(seq.object_visible[i]);
    EXPECT_GT(seq.visible_fraction[i], 0.4) << i;
    EXPECT_LT(seq.visible_fraction[i], 0.9) << i;
    mean += seq.visible_fraction[i] / 40;
  }
  EXPECT_NEAR(mean, 0.7, 0.1);
}

TEST(TrackScenesTest, IlluminationScalesTheFrameAsAsked) {
  TrackSceneOptions options = Options(TrackCondition::kIllumination, 21);
  options.noise_sigma = 0;
  const TrackSequence lit = Render(options);
  options.condition = TrackCondition::kSmooth;
  const TrackSequence plain = Render(options);
  for (int i : {0, 10, 20}) {
    const double t = i / 20.0;
    const double gain = 0.5 + 1.1 * t, offset = -10 + 20 * t;
    EXPECT_EQ(lit.gt_poses[i].Matrix(), plain.gt_poses[i].Matrix());
    // Over pixels the ramp does not saturate, the lit frame is gain * plain + offset.
    cv::Mat plain_f, lit_f;
    plain.frames[i].convertTo(plain_f, CV_32F);
    lit.frames[i].convertTo(lit_f, CV_32F);
    const cv::Mat expected = plain_f * gain + offset;
    const cv::Mat unsaturated = (expected > 1) & (expected < 254);
    ASSERT_GT(cv::countNonZero(unsaturated), 100000) << i;
    EXPECT_NEAR(cv::mean(lit_f, unsaturated)[0], cv::mean(expected, unsaturated)[0], 1.0) << i;
  }
  EXPECT_LT(cv::mean(lit.frames[0])[0], 0.6 * cv::mean(plain.frames[0])[0]);
  EXPECT_GT(cv::mean(lit.frames[20])[0], 1.3 * cv::mean(plain.frames[20])[0]);
}

TEST(TrackScenesTest, MotionBlurSmearsTheBox) {
  TrackSceneOptions options = Options(TrackCondition::kMotionBlur, 16);
  options.noise_sigma = 0;
  const TrackSequence blurred = Render(options);
  options.exposure = 0;
  const TrackSequence sharp = Render(options);
  int checked = 0;
  for (int i = 1; i + 1 < 16; ++i) {
    EXPECT_EQ(blurred.gt_poses[i].Matrix(), sharp.gt_poses[i].Matrix());
    // The smear the open shutter (0.6 frame) should give, from the neighbouring poses; the
    // motion turns round now and then, and there is no blur to see.
    const Eigen::Vector2d speed =
        (blurred.camera.Project(blurred.gt_poses[i + 1] * kTeaboxCentre) -
         blurred.camera.Project(blurred.gt_poses[i - 1] * kTeaboxCentre)) /
        2;
    if (0.6 * speed.norm() < 4) continue;
    ++checked;
    std::vector<cv::Point2f> hull;
    for (const cv::Point2d& p : Hull(blurred, i)) hull.emplace_back(p);
    const cv::Rect box = cv::boundingRect(hull) & cv::Rect(0, 0, 640, 480);
    cv::Mat detail_blurred, detail_sharp;
    cv::Laplacian(blurred.frames[i](box), detail_blurred, CV_32F);
    cv::Laplacian(sharp.frames[i](box), detail_sharp, CV_32F);
    EXPECT_LT(cv::norm(detail_blurred), 0.8 * cv::norm(detail_sharp)) << i;
  }
  EXPECT_GE(checked, 5);
}

TEST(TrackScenesTest, RefusesWhatItCannotRender) {
  TrackSceneOptions options = Options(TrackCondition::kSmooth, 2);
  options.front_face = 6;
  EXPECT_EQ(RenderTrackSequence(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = Options(TrackCondition::kSmooth, 0);
  EXPECT_EQ(RenderTrackSequence(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = Options(TrackCondition::kSmooth, 2);
  options.supersample = 9;
  EXPECT_EQ(RenderTrackSequence(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = Options(TrackCondition::kSmooth, 2);
  std::reverse(options.model.faces[2].begin(), options.model.faces[2].end());  // inward normal
  EXPECT_EQ(RenderTrackSequence(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = Options(TrackCondition::kSmooth, 2);
  options.model.faces[0] = {0, 1, 2};
  EXPECT_EQ(RenderTrackSequence(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = Options(TrackCondition::kSmooth, 2);
  options.model.points[4].z() += 0.01;  // face 2 and 3 no longer planar, and the box not convex
  EXPECT_EQ(RenderTrackSequence(options).status().code(), absl::StatusCode::kInvalidArgument);
  options = Options(TrackCondition::kSmooth, 2);
  options.distance = 0.1;  // the box reaches behind the near limit
  EXPECT_EQ(RenderTrackSequence(options).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST(TrackScenesTest, RendersAnotherConvexModel) {
  TrackSceneOptions options = Options(TrackCondition::kSmooth, 3);
  for (Eigen::Vector3d& p : options.model.points) p.y() *= 1.8;  // a deeper box
  options.front_face = 3;                                        // the z = 0 side
  const TrackSequence seq = Render(options);
  EXPECT_EQ(seq.face_image.cols, 330);
  EXPECT_EQ(seq.face_image.rows, 245);  // 0.068 * 1.8 m at 2000 px/m
}

// The wrapper's conventions (pose, camera matrix, triangles): on a clean silhouette rapid pulls a
// pose 1 cm off towards it. Only part way: OpenCV 4.6's rapid starts each line's search one pixel
// past the control point, so ties between the two pixels of a step edge go outward and every
// iteration inflates the outline a little; from the true pose it drifts 3 px in one iteration.

TEST(TrackRapidTest, RapidConvergesOnACleanSilhouette) {
  const TrackSequence seq = Render(Options(TrackCondition::kSmooth, 1));
  std::vector<cv::Point> hull_px;
  for (const cv::Point2d& p : Hull(seq, 0))
    hull_px.emplace_back(cvRound(p.x * 16), cvRound(p.y * 16));
  cv::Mat silhouette(480, 640, CV_8UC1, cv::Scalar(40));
  cv::fillConvexPoly(silhouette, hull_px, cv::Scalar(220), cv::LINE_AA, 4);
  auto tracker = RapidTracker::Create(seq.model, seq.camera, RapidKind::kRapid);
  ASSERT_TRUE(tracker.ok()) << tracker.status();
  const vision::SE3 start(seq.gt_poses[0].rotation(),
                          seq.gt_poses[0].translation() + Eigen::Vector3d(0.01, -0.005, 0));
  ASSERT_GT(MeanVertexErrorPx(seq, start, 0), 15);
  auto tracked = tracker->Track(silhouette, start);
  ASSERT_TRUE(tracked.ok()) << tracked.status();
  EXPECT_GT(tracker->last_match_ratio(), 0.9);
  EXPECT_LT(MeanVertexErrorPx(seq, *tracked, 0), 0.75 * MeanVertexErrorPx(seq, start, 0));
  auto still = tracker->Track(silhouette, seq.gt_poses[0]);
  ASSERT_TRUE(still.ok()) << still.status();
  EXPECT_LT(MeanVertexErrorPx(seq, *still, 0), 5);
}

// The peer on the textured smooth sequence from the true first pose. Loose: RAPID takes the
// strongest gradient on each search line, and print near the box's outline or clutter behind it
// often wins, so it is off by 5-25 px after one frame and drifts (on teabox_blender: 6 px after
// one frame from the true pose, 45 px by frame 17). It must run and stay on the box (about 300 px
// wide here), not be accurate.
TEST(TrackRapidTest, RapidFollowsTheSmoothSequence) {
  const TrackSequence seq = Render(Options(TrackCondition::kSmooth, 6));
  auto tracker = RapidTracker::Create(seq.model, seq.camera, RapidKind::kRapid);
  ASSERT_TRUE(tracker.ok()) << tracker.status();
  vision::SE3 pose = seq.gt_poses[0];
  for (int i = 1; i < 6; ++i) {
    auto tracked = tracker->Track(seq.frames[i], pose);
    ASSERT_TRUE(tracked.ok()) << i << ": " << tracked.status();
    pose = *tracked;
    EXPECT_GT(tracker->last_match_ratio(), 0.5) << i;
    EXPECT_LT(MeanVertexErrorPx(seq, pose, i), i == 1 ? 30 : 50) << i;
  }
}

TEST(TrackRapidTest, HistogramTrackersNeedColourAndRunOnIt) {
  TrackSceneOptions options = Options(TrackCondition::kSmooth, 5);
  options.keep_color = true;
  const TrackSequence seq = Render(options);
  for (RapidKind kind : {RapidKind::kOls, RapidKind::kGos}) {
    auto tracker = RapidTracker::Create(seq.model, seq.camera, kind);
    ASSERT_TRUE(tracker.ok()) << tracker.status();
    EXPECT_EQ(tracker->Track(seq.frames[1], seq.gt_poses[0]).status().code(),
              absl::StatusCode::kInvalidArgument);
    vision::SE3 pose = seq.gt_poses[0];
    for (int i = 1; i < 5; ++i) {
      auto tracked = tracker->Track(seq.color_frames[i], pose);
      ASSERT_TRUE(tracked.ok()) << RapidKindName(kind) << " " << i << ": " << tracked.status();
      pose = *tracked;
    }
    // They pick edges by colour histograms the random print does not favour: only ask that they
    // stay on the box.
    const Eigen::Vector2d centre = seq.camera.Project(pose * kTeaboxCentre);
    EXPECT_LT((centre - seq.camera.Project(seq.gt_poses[4] * kTeaboxCentre)).norm(), 60)
        << RapidKindName(kind);
  }
}

TEST(TrackRapidTest, RefusesWrongFramesAndModels) {
  const TrackSequence seq = Render(Options(TrackCondition::kSmooth, 1));
  auto tracker = RapidTracker::Create(seq.model, seq.camera, RapidKind::kRapid);
  ASSERT_TRUE(tracker.ok());
  EXPECT_EQ(tracker->Track(cv::Mat(240, 320, CV_8UC1), seq.gt_poses[0]).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(tracker->Track(cv::Mat(480, 640, CV_16UC1), seq.gt_poses[0]).status().code(),
            absl::StatusCode::kInvalidArgument);
  vision::CadModel lines_only;
  lines_only.points = {{0, 0, 0}, {1, 0, 0}};
  lines_only.lines = {{0, 1}};
  EXPECT_EQ(RapidTracker::Create(lines_only, seq.camera, RapidKind::kRapid).status().code(),
            absl::StatusCode::kInvalidArgument);
  // A pose that puts the box behind the camera: an error, not a crash.
  const vision::SE3 behind(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -1));
  EXPECT_FALSE(tracker->Track(seq.frames[0], behind).ok());
}

}  // namespace
}  // namespace bench
