#include "vision/tracking/surface_appearance.h"

#include <iostream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/vision/tracking/rendered_box.h"

namespace vision::tracking_internal {
namespace {

using testing_box::Box;
using testing_box::Camera;
using testing_box::LookAt;
using testing_box::Render;

struct Scene {
  CadModel box = Box(0.12, 0.08, 0.06);
  PinholeCamera camera = Camera();
  Geometry geometry = BuildGeometry(box);
  SE3 pose = LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.45);

  View At(const SE3& p) const {
    View view;
    BuildView(geometry, box, camera, p, &view);
    return view;
  }
};

TEST(SurfaceAppearanceTest, TheRecordedFrameAgreesWithItselfAndUnderAnotherExposure) {
  const Scene scene;
  const cv::Mat img = Render(scene.box, scene.camera, scene.pose, /*textured=*/true);
  const SurfaceAppearanceOptions options;
  SurfaceAppearance surface;
  EXPECT_FALSE(surface.laid_out());
  surface.Record(scene.At(scene.pose), img, options);
  EXPECT_TRUE(surface.laid_out());
  const AppearanceMatch same = surface.Compare(scene.At(scene.pose), img, options);
  EXPECT_GE(same.compared, 30);
  EXPECT_EQ(same.agreeing, same.compared);
  // Gain 0.6 and offset 40: normalised correlation does not see it.
  cv::Mat darker;
  img.convertTo(darker, CV_8UC1, 0.6, 40);
  const AppearanceMatch dark = surface.Compare(scene.At(scene.pose), darker, options);
  EXPECT_EQ(dark.compared, same.compared);
  EXPECT_GE(dark.agreement(), 0.95);
}

TEST(SurfaceAppearanceTest, AShiftedPoseAndACoveringPanelDisagree) {
  const Scene scene;
  const cv::Mat img = Render(scene.box, scene.camera, scene.pose, /*textured=*/true);
  const SurfaceAppearanceOptions options;
  SurfaceAppearance surface;
  surface.Record(scene.At(scene.pose), img, options);
  // 8 mm sideways at 0.45 m: about 10 px, the drift of a tracker on the wrong edges.
  Vector6d xi;
  xi << 0.008, 0, 0, 0, 0, 0;
  const SE3 shifted = SE3::Exp(xi) * scene.pose;
  EXPECT_LT(surface.Compare(scene.At(shifted), img, options).agreement(), 0.3);
  // A textured panel over the whole box.
  cv::Mat covered = img.clone();
  cv::Mat panel(img.size(), CV_8UC1);
  cv::RNG(3).fill(panel, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(panel, panel, cv::Size(0, 0), 3);
  cv::normalize(panel, panel, 0, 255, cv::NORM_MINMAX);
  panel.copyTo(covered);
  const AppearanceMatch hidden = surface.Compare(scene.At(scene.pose), covered, options);
  EXPECT_GE(hidden.compared, 30);
  EXPECT_LT(hidden.agreement(), 0.2);
}

TEST(SurfaceAppearanceTest, FlatFacesGiveNoEvidenceAndClearForgets) {
  const Scene scene;
  const cv::Mat flat = Render(scene.box, scene.camera, scene.pose);
  const SurfaceAppearanceOptions options;
  SurfaceAppearance surface;
  surface.Record(scene.At(scene.pose), flat, options);
  EXPECT_EQ(surface.Compare(scene.At(scene.pose), flat, options).compared, 0);
  surface.Clear();
  EXPECT_FALSE(surface.laid_out());
  EXPECT_EQ(surface.Compare(scene.At(scene.pose), flat, options).compared, 0);
}

// A stored CAD model may hold any faces: a floor 20 m across seen from 0.45 m would take about
// 600,000 patches at the 3 px spacing, and a diagonal sliver 1 km long has a bounding box of a
// square kilometre. The budget counts the faces' bounding boxes, so at most 400 patches are laid
// out whatever the faces: the spacing of every face grows instead. (Such a model then has few or
// no whole patches in view and the edges alone decide. Sharing the budget out smallest face first
// kept the box's patches here, but on the tuning seeds 2 and 3, where close-ups pass the budget,
// it gave 389 frames within 2 px against 411: a box's large faces carry its texture.)
TEST(SurfaceAppearanceTest, AHugeOrOddFaceLaysOutAtMost400Patches) {
  Scene scene;
  const int floor_first = static_cast<int>(scene.box.points.size());
  for (const Eigen::Vector2d& q : {Eigen::Vector2d(-10, -10), {10, -10}, {10, 10}, {-10, 10}}) {
    scene.box.points.emplace_back(q.x(), q.y(), -0.2);
  }
  scene.box.faces.push_back({floor_first, floor_first + 1, floor_first + 2, floor_first + 3});
  const int sliver_first = static_cast<int>(scene.box.points.size());
  scene.box.points.emplace_back(0, 0, -0.3);
  scene.box.points.emplace_back(1000, 1000, -0.3);
  scene.box.points.emplace_back(1000, 1000.000001, -0.3);
  scene.geometry = BuildGeometry(scene.box);
  scene.pose = LookAt(Eigen::Vector3d(0.2, -0.1, 1), 0.45);
  cv::Mat textured(scene.camera.height(), scene.camera.width(), CV_8UC1);
  cv::RNG(5).fill(textured, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(textured, textured, cv::Size(0, 0), 3);
  cv::normalize(textured, textured, 0, 255, cv::NORM_MINMAX);
  const SurfaceAppearanceOptions options;
  for (bool with_sliver : {false, true}) {
    if (with_sliver) {
      scene.box.faces.push_back({sliver_first, sliver_first + 1, sliver_first + 2});
      scene.geometry = BuildGeometry(scene.box);
    }
    SurfaceAppearance surface;
    surface.Record(scene.At(scene.pose), textured, options);
    EXPECT_TRUE(surface.laid_out());
    const AppearanceMatch near = surface.Compare(scene.At(scene.pose), textured, options);
    // Unbounded, the floor alone would put about 1,300 patches in this view.
    EXPECT_LE(near.compared, 400);
    std::cerr << "patches compared" << (with_sliver ? " with the sliver: " : ": ")
              << near.compared << "\n";
  }
}

}  // namespace
}  // namespace vision::tracking_internal
