#include "vision/planar/planar_pose.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace vision {
namespace {

PinholeCamera Camera() { return PinholeCamera::Create(700, 700, 320, 240, {}, 640, 480).value(); }

PlanarModel FrontalModel(int width, int height, double width_m) {
  PlanarModel model;
  model.image_width = width;
  model.image_height = height;
  model.width_m = width_m;
  return model;
}

// A face of the teabox (its .cao's face "0 1 2 3", the plane y = 0) shown by a 330x160 image.
PlanarModel TeaboxFaceModel() {
  PlanarModel model = FrontalModel(330, 160, 0.165);
  model.image_points = {{0, 0}, {0, 160}, {330, 160}, {330, 0}};
  model.cad_points = {{0, 0, 0}, {0, 0, -0.08}, {0.165, 0, -0.08}, {0.165, 0, 0}};
  return model;
}

// A detection of `frame`'s model seen at `pose`: a grid of inliers projected exactly (plus
// Gaussian pixel noise) and the homography through its anchor points.
PlanarDetection DetectionAt(const PlanarModel& model, const PlanarObjectFrame& frame,
                            const SE3& pose, double noise_px, uint32_t seed) {
  const PinholeCamera camera = Camera();
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, noise_px);
  PlanarDetection d;
  d.present = true;
  for (int y = 5; y < model.image_height; y += 15) {
    for (int x = 5; x < model.image_width; x += 15) {
      const Eigen::Vector2d p = camera.Project(pose * frame.ToObject({double(x), double(y)}));
      d.inlier_model.push_back({double(x), double(y)});
      d.inlier_scene.push_back({p.x() + noise(rng), p.y() + noise(rng)});
    }
  }
  std::vector<cv::Point2f> from, to;
  for (int i = 0; i < 4; ++i) {
    const Point2d a = frame.anchor_pixels()[i];
    const Eigen::Vector2d p = camera.Project(pose * frame.anchor_points()[i]);
    from.emplace_back(a.x, a.y);
    to.emplace_back(p.x(), p.y());
  }
  const cv::Mat h = cv::getPerspectiveTransform(from, to);
  for (int i = 0; i < 9; ++i) d.homography[i] = h.at<double>(i / 3, i % 3);
  d.inliers = static_cast<int>(d.inlier_model.size());
  return d;
}

SE3 TiltedPose(double tilt_deg) {
  const double t = tilt_deg * M_PI / 180;
  return SE3(ExpSO3(Eigen::Vector3d(t, 0.2, 0.1)), Eigen::Vector3d(0.02, -0.01, 0.6));
}

TEST(PlanarObjectFrameTest, FrontalModelIsCentredAndMetric) {
  const PlanarObjectFrame frame = PlanarObjectFrame::Create(FrontalModel(400, 300, 0.2)).value();
  EXPECT_TRUE(frame.ToObject({200, 150}).isZero(1e-12));
  EXPECT_TRUE(frame.ToObject({400, 300}).isApprox(Eigen::Vector3d(0.1, 0.075, 0), 1e-12));
  EXPECT_TRUE(frame.anchor_points()[0].isApprox(Eigen::Vector3d(-0.1, -0.075, 0), 1e-12));
}

TEST(PlanarObjectFrameTest, CadFacePlacesImagePointsOnCadPoints) {
  const PlanarModel model = TeaboxFaceModel();
  const PlanarObjectFrame frame = PlanarObjectFrame::Create(model).value();
  for (int i = 0; i < 4; ++i) {
    const Point3d& c = model.cad_points[i];
    EXPECT_TRUE(frame.ToObject(model.image_points[i]).isApprox(Eigen::Vector3d(c.x, c.y, c.z),
                                                               1e-9))
        << i;
  }
  // The image's centre is the face's centre.
  EXPECT_TRUE(frame.ToObject({165, 80}).isApprox(Eigen::Vector3d(0.0825, 0, -0.04), 1e-9));
}

TEST(PlanarObjectFrameTest, RefusesBadCadCorrespondences) {
  PlanarModel model = TeaboxFaceModel();
  // The teabox's .init points: 4 corners of the box, not of one face.
  model.cad_points = {{0, 0, 0}, {0.165, 0, 0}, {0.165, 0, -0.08}, {0.165, 0.068, -0.08}};
  EXPECT_EQ(PlanarObjectFrame::Create(model).status().code(), absl::StatusCode::kInvalidArgument);
  model = TeaboxFaceModel();
  model.image_points[1] = {165, 80};  // on the line from point 0 to point 2
  EXPECT_EQ(PlanarObjectFrame::Create(model).status().code(), absl::StatusCode::kInvalidArgument);
  model = TeaboxFaceModel();
  model.cad_points.pop_back();
  EXPECT_EQ(PlanarObjectFrame::Create(model).status().code(), absl::StatusCode::kInvalidArgument);
  model = TeaboxFaceModel();
  model.cad_points[3] = model.cad_points[0];
  EXPECT_EQ(PlanarObjectFrame::Create(model).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(PlanarPoseTest, ExactCorrespondencesGiveTheExactPose) {
  for (const PlanarModel& model : {FrontalModel(400, 300, 0.2), TeaboxFaceModel()}) {
    const PlanarObjectFrame frame = PlanarObjectFrame::Create(model).value();
    for (double tilt : {0.0, 30.0, 60.0}) {
      const SE3 truth = model.cad_points.empty()
                            ? TiltedPose(tilt)
                            : TiltedPose(tilt) * SE3(ExpSO3({M_PI / 2, 0, 0}), {-0.08, 0, 0});
      const PlanarPose pose =
          EstimatePlanarPose(frame, DetectionAt(model, frame, truth, 0, 1), Camera()).value();
      EXPECT_LT(RotationDistanceDeg(pose.camera_from_object.rotation(), truth.rotation()), 1e-6)
          << tilt;
      EXPECT_LT((pose.camera_from_object.translation() - truth.translation()).norm(), 1e-8);
      EXPECT_LT(pose.rms_px, 1e-6);
      EXPECT_EQ(pose.points, DetectionAt(model, frame, truth, 0, 1).inliers);
    }
  }
}

TEST(PlanarPoseTest, NoisyInliersGiveAnAccuratePoseAndRejectTheMirrorSolution) {
  const PlanarModel model = FrontalModel(400, 300, 0.2);
  const PlanarObjectFrame frame = PlanarObjectFrame::Create(model).value();
  const SE3 truth = TiltedPose(40);
  const PlanarPose pose =
      EstimatePlanarPose(frame, DetectionAt(model, frame, truth, 0.5, 7), Camera()).value();
  EXPECT_LT(RotationDistanceDeg(pose.camera_from_object.rotation(), truth.rotation()), 0.3);
  EXPECT_LT((pose.camera_from_object.translation() - truth.translation()).norm(), 0.002);
  EXPECT_NEAR(pose.rms_px, 0.5 * std::sqrt(2.0), 0.15);
  // At 40 degrees of tilt the other solution of the plane's ambiguity explains the inliers far
  // worse.
  EXPECT_GT(pose.alternative_rms_px, 3 * pose.rms_px);
}

TEST(PlanarPoseTest, RefusesADetectionWithoutInliers) {
  const PlanarModel model = FrontalModel(400, 300, 0.2);
  const PlanarObjectFrame frame = PlanarObjectFrame::Create(model).value();
  PlanarDetection d = DetectionAt(model, frame, TiltedPose(10), 0, 1);
  d.inlier_model.resize(3);
  d.inlier_scene.resize(3);
  EXPECT_EQ(EstimatePlanarPose(frame, d, Camera()).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace vision
