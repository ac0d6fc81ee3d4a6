#include "vision/tracking/edge_tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/test_data.h"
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

Vector6d Twist(double tx, double ty, double tz, double rx, double ry, double rz) {
  Vector6d xi;
  xi << tx, ty, tz, rx, ry, rz;
  return xi;
}

constexpr double kDeg = M_PI / 180;

TEST(EdgeTrackerTest, ConvergesFromAPerturbedPose) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const cv::Mat img = Render(box, camera, truth);
  // About 2 degrees (about the box's centre: on the camera side, 2 degrees would sweep the image
  // 20 px) and 5 mm, in several directions.
  const std::vector<Vector6d> perturbations = {
      Twist(0.005, 0, 0, 0, 2 * kDeg, 0), Twist(0, -0.004, 0.003, 1.4 * kDeg, 0, 1.4 * kDeg),
      Twist(-0.003, 0.003, -0.003, -1.2 * kDeg, 1.2 * kDeg, -1.2 * kDeg),
      Twist(0, 0, 0.005, 0, 0, -2 * kDeg)};
  for (const Vector6d& xi : perturbations) {
    EdgeTracker tracker(box, camera);
    const SE3 start = truth * SE3::Exp(xi);
    ASSERT_GT(CornerErrorPx(box, camera, start, truth), 3);
    const auto result = tracker.Track(img, start);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_FALSE(result->lost);
    EXPECT_GT(result->matched_fraction, 0.8);
    EXPECT_LT(CornerErrorPx(box, camera, result->pose, truth), 0.3) << xi.transpose();
    EXPECT_LT(result->residual_px, 0.5);
    EXPECT_EQ(result->visible_edges.size(), 9u);
  }
}

TEST(EdgeTrackerTest, ABlankImageIsLost) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  EdgeTracker tracker(box, Camera());
  const SE3 pose = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const auto result = tracker.Track(cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(128)), pose);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->lost);
  EXPECT_EQ(result->matched, 0);
  EXPECT_GT(result->control_points, 50);
  EXPECT_TRUE(result->pose.Matrix().isApprox(pose.Matrix()));
}

// A panel with edges everywhere slides over the tracked box: the edge search still finds edges
// near most of the outline, but the surface inside it is no longer the box's.
TEST(EdgeTrackerTest, ATexturedPanelOverTheBoxIsLostByItsSurface) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 pose = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const cv::Mat seen = Render(box, camera, pose, /*textured=*/true);
  cv::Mat panel(seen.size(), CV_8UC1);
  cv::RNG(3).fill(panel, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(panel, panel, cv::Size(0, 0), 1.5);
  cv::normalize(panel, panel, 0, 255, cv::NORM_MINMAX);
  for (const double agreement : {0.0, EdgeTrackerOptions{}.min_surface_agreement}) {
    EdgeTrackerOptions options;
    options.min_surface_agreement = agreement;
    EdgeTracker tracker(box, camera, options);
    const auto first = tracker.Track(seen, pose);  // records the surface
    ASSERT_TRUE(first.ok()) << first.status();
    ASSERT_FALSE(first->lost);
    EXPECT_EQ(first->surface_patches, 0);
    const auto again = tracker.Track(seen, first->pose);
    ASSERT_TRUE(again.ok()) << again.status();
    EXPECT_FALSE(again->lost);
    if (agreement > 0) {
      EXPECT_GE(again->surface_patches, 30);
      EXPECT_GE(again->surface_agreement, 0.95);
    }
    const auto covered = tracker.Track(panel, again->pose);
    ASSERT_TRUE(covered.ok()) << covered.status();
    EXPECT_GE(covered->matched_fraction, options.min_matched_fraction);
    EXPECT_EQ(covered->lost, agreement > 0) << "surface test at " << agreement;
  }
}

TEST(AlignToEdgesTest, MovesATiltedPoseOntoTheEdgesAndRefusesABlankImage) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  // A pose tilted by 2.5 degrees about the box's centre: what a small face's homography leaves.
  const SE3 start = truth * SE3::Exp(Twist(0, 0, 0, 2.5 * kDeg, 0, 0));
  ASSERT_GT(RotationDistanceDeg(start.rotation(), truth.rotation()), 2.4);
  const auto aligned = AlignToEdges(box, camera, Render(box, camera, truth), start);
  ASSERT_TRUE(aligned.ok()) << aligned.status();
  ASSERT_TRUE(aligned->has_value());
  EXPECT_LT(RotationDistanceDeg((*aligned)->rotation(), truth.rotation()), 0.3);
  const auto blank =
      AlignToEdges(box, camera, cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(128)), start);
  ASSERT_TRUE(blank.ok()) << blank.status();
  EXPECT_FALSE(blank->has_value());
  EXPECT_FALSE(AlignToEdges(box, camera, cv::Mat(10, 10, CV_8UC1), start).ok());
}

// A pose 16 mm off: the wide search's strongest edges leave the fit about 8 px off on this frame;
// searching again near the pose found brings it onto the outline.
TEST(EdgeTrackerTest, TheRefiningSearchBringsAFarPoseOntoTheOutline) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const SE3 off = SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.016, 0, 0)) * truth;
  const cv::Mat frame = Render(box, camera, truth);
  EdgeTrackerOptions wide_only;
  wide_only.refine_search_px = 0;
  for (const bool refine : {false, true}) {
    EdgeTracker tracker(box, camera, refine ? EdgeTrackerOptions{} : wide_only);
    absl::StatusOr<EdgeTrackResult> result = tracker.Track(frame, off);
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_FALSE(result->lost);
    const double error = CornerErrorPx(box, camera, result->pose, truth);
    if (refine) {
      EXPECT_LT(error, 0.5);
    } else {
      EXPECT_GT(error, 5);
    }
  }
}

// A box that moved about 20 px since the last frame (a dropped frame between them) is beyond the
// reach of the search at full resolution (12 px and the refining 4) and within that of one coarser
// level first.
TEST(EdgeTrackerTest, AnExtraPyramidLevelReachesTwiceAsFar) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 last = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const SE3 moved = SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.014, -0.007, 0)) * last;
  for (const int extra : {0, 1}) {
    EdgeTracker tracker(box, camera);
    ASSERT_TRUE(tracker.Track(Render(box, camera, last), last).ok());
    ASSERT_GT(CornerErrorPx(box, camera, last, moved), 20);
    absl::StatusOr<EdgeTrackResult> result =
        tracker.Track(Render(box, camera, moved), last, {}, extra);
    ASSERT_TRUE(result.ok()) << result.status();
    if (extra == 0) {
      EXPECT_TRUE(result->lost);
    } else {
      ASSERT_FALSE(result->lost);
      EXPECT_LT(CornerErrorPx(box, camera, result->pose, moved), 0.5);
    }
  }
}

// The face seen most nearly face-on printed with a strong-contrast panel 25 % inside its outline,
// as packaging often is: along the normals of its edges the panel's edge is the strongest. A fresh
// tracker 2 px off fits the outline when it keeps the two strongest edges and fits the nearer;
// keeping only the strongest, it fits the panel.
TEST(EdgeTrackerTest, AStrongerPrintedEdgeInsideTheOutlineDoesNotPullTheFit) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 truth = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const Eigen::Vector3d eye = -(truth.rotation().transpose() * truth.translation());
  const std::vector<int>* frontal = nullptr;
  double best_cosine = 0;
  for (const std::vector<int>& face : box.faces) {
    const Eigen::Vector3d n = (box.points[face[1]] - box.points[face[0]])
                                  .cross(box.points[face[2]] - box.points[face[0]]);
    const double cosine = n.normalized().dot((eye - box.points[face[0]]).normalized());
    if (cosine > best_cosine) {
      best_cosine = cosine;
      frontal = &face;
    }
  }
  ASSERT_NE(frontal, nullptr);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int i : *frontal) centre += box.points[i] / frontal->size();
  std::vector<cv::Point> panel;
  for (int i : *frontal) {
    const Eigen::Vector2d q = camera.Project(truth * (centre + 0.75 * (box.points[i] - centre)));
    panel.emplace_back(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
  }
  cv::Mat frame = Render(box, camera, truth);
  const int face_gray = frame.at<uchar>((panel[0] + panel[2]) / 2);
  cv::fillConvexPoly(frame, panel, cv::Scalar(face_gray < 128 ? 255 : 0), cv::LINE_AA);
  const SE3 off = SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.0015, -0.001, 0)) * truth;
  ASSERT_GT(CornerErrorPx(box, camera, off, truth), 1.5);
  for (const int hypotheses : {1, 2}) {
    EdgeTrackerOptions options;
    options.edge_hypotheses = hypotheses;
    EdgeTracker tracker(box, camera, options);
    absl::StatusOr<EdgeTrackResult> result = tracker.Track(frame, off);
    ASSERT_TRUE(result.ok()) << result.status();
    const double error = CornerErrorPx(box, camera, result->pose, truth);
    if (hypotheses == 1) {
      EXPECT_GT(error, 3);
    } else {
      EXPECT_FALSE(result->lost);
      EXPECT_LT(error, 0.3);
    }
  }
}

TEST(EdgeTrackerTest, RefusesWrongImagesAndOptions) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const SE3 pose = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  EdgeTracker tracker(box, Camera());
  for (const cv::Mat& img : {cv::Mat(), cv::Mat(kHeight, kWidth, CV_8UC3, cv::Scalar::all(0)),
                             cv::Mat(kHeight, kWidth, CV_16UC1, cv::Scalar(0)),
                             cv::Mat(kHeight / 2, kWidth / 2, CV_8UC1, cv::Scalar(0))}) {
    EXPECT_EQ(tracker.Track(img, pose).status().code(), absl::StatusCode::kInvalidArgument);
  }
  const cv::Mat img(kHeight, kWidth, CV_8UC1, cv::Scalar(0));
  EXPECT_EQ(tracker.Track(img, pose, {}, -1).status().code(), absl::StatusCode::kInvalidArgument);
  for (auto change : std::vector<void (*)(EdgeTrackerOptions&)>{
           [](EdgeTrackerOptions& o) { o.search_range_px = 0; },
           [](EdgeTrackerOptions& o) { o.search_range_px = 65; },
           [](EdgeTrackerOptions& o) { o.pyramid_levels = 5; },
           [](EdgeTrackerOptions& o) { o.control_point_spacing_px = 0; },
           [](EdgeTrackerOptions& o) { o.iterations = 0; },
           [](EdgeTrackerOptions& o) { o.refine_search_px = -1; },
           [](EdgeTrackerOptions& o) { o.refine_search_px = 65; },
           [](EdgeTrackerOptions& o) { o.edge_hypotheses = 0; },
           [](EdgeTrackerOptions& o) { o.edge_hypotheses = 5; },
           [](EdgeTrackerOptions& o) { o.near_plane_m = 0; }}) {
    EdgeTrackerOptions options;
    change(options);
    EdgeTracker bad(box, Camera(), options);
    EXPECT_EQ(bad.Track(img, pose).status().code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(EdgeTrackerTest, StopCancels) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  EdgeTracker tracker(box, Camera());
  const SE3 pose = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const auto result = tracker.Track(Render(box, Camera(), pose), pose, [] { return true; });
  EXPECT_EQ(result.status().code(), absl::StatusCode::kCancelled);
}

// After one frame each edge expects its intensity step's sign: the photographic negative of the
// same view then offers only steps of the wrong sign, until Reset forgets them.
TEST(EdgeTrackerTest, RemembersEachEdgesPolarityUntilReset) {
  const CadModel box = Box(0.12, 0.08, 0.06);
  const PinholeCamera camera = Camera();
  const SE3 pose = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);
  const cv::Mat img = Render(box, camera, pose);
  cv::Mat negative;
  cv::bitwise_not(img, negative);
  EdgeTracker tracker(box, camera);
  const auto first = tracker.Track(img, pose);
  ASSERT_TRUE(first.ok());
  ASSERT_GT(first->matched_fraction, 0.8);
  const auto inverted = tracker.Track(negative, pose);
  ASSERT_TRUE(inverted.ok());
  EXPECT_LT(inverted->matched_fraction, 0.3);
  tracker.Reset();
  const auto after_reset = tracker.Track(negative, pose);
  ASSERT_TRUE(after_reset.ok());
  EXPECT_GT(after_reset->matched_fraction, 0.8);
  EXPECT_LT(CornerErrorPx(box, camera, after_reset->pose, pose), 0.3);
}

TEST(VisibleEdgesTest, FaceOnShowsTheFrontFaceOnly) {
  const CadModel box = Box(0.1, 0.1, 0.1);
  const PinholeCamera camera = Camera();
  const SE3 pose = LookAt(Eigen::Vector3d(0, 0, 1), 0.5);  // on the axis through the top face
  const std::vector<ImageSegment> edges = VisibleEdges(box, camera, pose);
  ASSERT_EQ(edges.size(), 4u);
  // Each runs between two projected corners of the top face (z = +0.05: points 4..7).
  for (const ImageSegment& s : edges) {
    for (const Eigen::Vector2d& end : {s.a, s.b}) {
      double nearest = 1e9;
      for (int i = 4; i < 8; ++i) {
        nearest = std::min(nearest, (camera.Project(pose * box.points[i]) - end).norm());
      }
      EXPECT_LT(nearest, 1e-6);
    }
  }
}

TEST(VisibleEdgesTest, FromACornerShowsNineEdges) {
  const CadModel box = Box(0.1, 0.1, 0.1);
  const std::vector<ImageSegment> edges =
      VisibleEdges(box, Camera(), LookAt(Eigen::Vector3d(1, 1.2, 0.9), 0.6));
  EXPECT_EQ(edges.size(), 9u);  // 6 on the silhouette, 3 between the front faces
}

// A thin pillar in front of a wide box hides the middle of the box's near top edge: that edge
// shows as two segments with a gap where the pillar covers it.
TEST(VisibleEdgesTest, FacesInFrontHideEdges) {
  CadModel scene = Box(0.2, 0.06, 0.06);
  const CadModel pillar = Box(0.02, 0.02, 0.2, Eigen::Vector3d(0, -0.08, 0));
  for (std::vector<int> face : pillar.faces) {
    for (int& i : face) i += 8;
    scene.faces.push_back(face);
  }
  scene.points.insert(scene.points.end(), pillar.points.begin(), pillar.points.end());
  const PinholeCamera camera = Camera();
  const SE3 pose = LookAt(Eigen::Vector3d(0, -1, 0.25), 0.6);
  // The box's near top edge, 4-5 (y = -0.03, z = +0.03), passes behind the pillar.
  const Eigen::Vector2d c = camera.Project(pose * scene.points[4]);
  const Eigen::Vector2d d = camera.Project(pose * scene.points[5]);
  int on_near_edge = 0;
  double covered = (d - c).norm();
  for (const ImageSegment& s : VisibleEdges(scene, camera, pose)) {
    const Eigen::Vector2d dir = (d - c).normalized();
    const auto off = [&](const Eigen::Vector2d& p) {
      return std::abs(dir.x() * (p - c).y() - dir.y() * (p - c).x());
    };
    if (off(s.a) < 1e-6 && off(s.b) < 1e-6) {
      ++on_near_edge;
      covered -= (s.b - s.a).norm();
    }
  }
  EXPECT_EQ(on_near_edge, 2);
  // The gap is the pillar's width there: 0.02 m at the pillar's depth, give or take perspective.
  const double pillar_px = 600 * 0.02 / (pose * Eigen::Vector3d(0, -0.08, 0.03)).z();
  EXPECT_GT(covered, 0.8 * pillar_px);
  EXPECT_LT(covered, 1.2 * pillar_px);
}

TEST(VisibleEdgesTest, TheNearPlaneCutsEdges) {
  const CadModel box = Box(0.1, 0.1, 0.1);
  const PinholeCamera camera = Camera();
  // Face-on, the top face is 0.45 m away.
  const SE3 face_on = LookAt(Eigen::Vector3d(0, 0, 1), 0.5);
  EXPECT_EQ(VisibleEdges(box, camera, face_on, 0.44).size(), 4u);
  EXPECT_TRUE(VisibleEdges(box, camera, face_on, 0.46).empty());
  // From a corner, a near plane between the nearest vertex (7) and its neighbours shortens the
  // three edges from it: none reaches its image any more, and all nine remain.
  const SE3 corner = LookAt(Eigen::Vector3d(1, 1.2, 0.9), 0.6);
  double neighbours = 1e9;
  for (int i : {3, 5, 6}) neighbours = std::min(neighbours, (corner * box.points[i]).z());
  const double near = 0.5 * ((corner * box.points[7]).z() + neighbours);
  const std::vector<ImageSegment> cut = VisibleEdges(box, camera, corner, near);
  EXPECT_EQ(cut.size(), 9u);
  const Eigen::Vector2d apex = camera.Project(corner * box.points[7]);
  for (const ImageSegment& s : cut) {
    EXPECT_GT((s.a - apex).norm(), 5);
    EXPECT_GT((s.b - apex).norm(), 5);
  }
}

// ---- The rendered teabox sequence (ViSP's Blender data), with ground truth.

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

SE3 ReadPose(const std::string& path) {
  std::ifstream in(path);
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) in >> m(i / 4, i % 4);
  return SE3(NearestRotation(m.topLeftCorner<3, 3>()), m.topRightCorner<3, 1>());
}

TEST(EdgeTrackerTest, TracksTheTeaboxSequence) {
  const std::string dir = testdata::Shared("tracking/teabox_blender");
  RECOG_REQUIRE_FILE(cao, dir + "/model/teabox.cao");
  const auto model = ParseCao(ReadText(cao));
  ASSERT_TRUE(model.ok()) << model.status();
  // Camera_L.xml says px = py = 700, u0 = 320, v0 = 240: Blender's principal point is the sensor
  // centre with the origin at the top-left pixel's corner, while PinholeCamera puts the origin at
  // that pixel's centre, so the renders' principal point is (319.5, 239.5). (With 320, 240 every
  // pose fits the images half a pixel off, about 0.7 px of corner error.)
  const PinholeCamera camera = *PinholeCamera::Create(700, 700, 319.5, 239.5, {}, 640, 480);
  EdgeTracker tracker(*model, camera);
  auto path = [&](const char* format, int frame) {
    char name[64];
    std::snprintf(name, sizeof name, format, frame);
    return dir + name;
  };
  SE3 pose = ReadPose(path("/ground-truth/Camera_L_%04d.txt", 1));
  double sum = 0;
  constexpr int kFrames = 49;
  for (int frame = 1; frame <= kFrames; ++frame) {
    RECOG_REQUIRE_FILE(image_path, path("/color/%04d_L.jpg", frame));
    const cv::Mat gray = cv::imread(image_path, cv::IMREAD_GRAYSCALE);
    const auto result = tracker.Track(gray, pose);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_FALSE(result->lost) << "frame " << frame;
    pose = result->pose;
    const SE3 truth = ReadPose(path("/ground-truth/Camera_L_%04d.txt", frame));
    const double error = CornerErrorPx(*model, camera, pose, truth);
    EXPECT_LT(error, 2.0) << "frame " << frame;
    sum += error;
  }
  EXPECT_LT(sum / kFrames, 0.8);
}

}  // namespace
}  // namespace vision
