#include "vision/tracking/surface_appearance.h"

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

}  // namespace
}  // namespace vision::tracking_internal
