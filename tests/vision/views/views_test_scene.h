// Seeded point-feature objects and posed views for the views-model tests (no rendering: the points
// a detector would find, with pixel noise and uniform background points).
#ifndef RECOGNITION_TESTS_VISION_VIEWS_VIEWS_TEST_SCENE_H_
#define RECOGNITION_TESTS_VISION_VIEWS_VIEWS_TEST_SCENE_H_

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"
#include "vision/views/em_learning.h"

namespace vision::testing {

inline PinholeCamera TestCamera() {
  return PinholeCamera::Create(500, 500, 319.5, 239.5, {}, 640, 480).value();
}

// `n` points in a 0.2 m cube, at least 2 cm apart.
inline std::vector<Eigen::Vector3d> TestObject(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  std::vector<Eigen::Vector3d> out;
  while (static_cast<int>(out.size()) < n) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    bool clear = true;
    for (const Eigen::Vector3d& q : out) clear = clear && (p - q).norm() >= 0.02;
    if (clear) out.push_back(p);
  }
  return out;
}

// A camera 0.6 m from the origin along a random direction, looking at it, randomly rolled.
inline SE3 TestPose(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  const Eigen::Vector3d d = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  const double roll = std::uniform_real_distribution<double>(0, 6.28)(rng);
  return SE3(LookAtRotation(d, roll), Eigen::Vector3d(0, 0, 0.6));
}

// The object's projections with `noise_px` Gaussian noise plus as many uniform background points
// (nullptr object: `background` points only).
inline std::vector<Eigen::Vector2d> TestPoints(const std::vector<Eigen::Vector3d>* object,
                                               const SE3& pose, double noise_px, int background,
                                               std::mt19937& rng) {
  const PinholeCamera camera = TestCamera();
  std::normal_distribution<double> noise(0, noise_px);
  std::uniform_real_distribution<double> ux(0, 639), uy(0, 479);
  std::vector<Eigen::Vector2d> out;
  if (object != nullptr) {
    for (const Eigen::Vector3d& p : *object)
      out.push_back(camera.Project(pose * p) + Eigen::Vector2d(noise(rng), noise(rng)));
  }
  for (int b = 0; b < background; ++b) out.emplace_back(ux(rng), uy(rng));
  return out;
}

inline std::vector<PosedPoints> TestViews(const std::vector<Eigen::Vector3d>& object, int views,
                                          unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<PosedPoints> out;
  for (int v = 0; v < views; ++v) {
    const SE3 pose = TestPose(rng);
    out.push_back(
        {pose, TestCamera(), TestPoints(&object, pose, 1.0, static_cast<int>(object.size()), rng)});
  }
  return out;
}

}  // namespace vision::testing

#endif  // RECOGNITION_TESTS_VISION_VIEWS_VIEWS_TEST_SCENE_H_
