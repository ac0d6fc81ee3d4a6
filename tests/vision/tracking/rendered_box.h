// A box model, a camera looking at it and an exact rendering of it: the scenes of the tracking
// tests.
#ifndef RECOGNITION_TESTS_VISION_TRACKING_RENDERED_BOX_H_
#define RECOGNITION_TESTS_VISION_TRACKING_RENDERED_BOX_H_

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"
#include "vision/tracking/cad_model.h"

namespace vision::testing_box {

constexpr int kWidth = 640, kHeight = 480;

inline PinholeCamera Camera() {
  return *PinholeCamera::Create(600, 600, 319.5, 239.5, {}, kWidth, kHeight);
}

// An axis-aligned box centred on the origin, faces wound outwards.
inline CadModel Box(double sx, double sy, double sz, const Eigen::Vector3d& centre = {0, 0, 0}) {
  CadModel m;
  for (int i = 0; i < 8; ++i) {
    m.points.push_back(centre + Eigen::Vector3d((i & 1 ? 0.5 : -0.5) * sx,
                                                (i & 2 ? 0.5 : -0.5) * sy,
                                                (i & 4 ? 0.5 : -0.5) * sz));
  }
  m.faces = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  return m;
}

// The camera `distance` from the origin, along `from` (object frame), looking at the origin.
inline SE3 LookAt(const Eigen::Vector3d& from, double distance) {
  const Eigen::Vector3d z = -from.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d(0, 0, 1)).norm() > 1e-6
                                ? z.cross(Eigen::Vector3d(0, 0, 1)).normalized()
                                : Eigen::Vector3d(1, 0, 0);
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;  // rows: camera axes in the object frame
  r.row(0) = x;
  r.row(1) = y;
  r.row(2) = z;
  return SE3(r, -r * (distance * from.normalized()));
}

// A face's printed texture: seeded discs a little lighter or darker than the face's own gray,
// faint enough (steps of 18 gray levels) that the edge search, which needs 12 gray levels a pixel,
// sees the face's outline rather than them.
inline cv::Mat FaceTexture(int face) {
  const int gray = 110 + 25 * face;
  cv::Mat texture(256, 256, CV_8UC1, cv::Scalar(gray));
  cv::RNG rng(100 + face);
  for (int i = 0; i < 150; ++i) {
    cv::circle(texture, cv::Point(rng.uniform(0, 256), rng.uniform(0, 256)), rng.uniform(4, 14),
               cv::Scalar(gray + (rng.uniform(0, 2) ? 18 : -18)), cv::FILLED, cv::LINE_AA);
  }
  return texture;
}

// The model's front faces filled far to near with distinct grays (or, `textured`, each quad face
// with its FaceTexture) on a gray background, drawn at 4x resolution and area-averaged down
// (exact anti-aliasing), lightly blurred and with fixed-seed noise: a rendered box.
inline cv::Mat Render(const CadModel& m, const PinholeCamera& camera, const SE3& pose,
                      bool textured = false) {
  constexpr int kScale = 4;
  const PinholeCamera fine = *PinholeCamera::Create(
      camera.fx() * kScale, camera.fy() * kScale, (camera.cx() + 0.5) * kScale - 0.5,
      (camera.cy() + 0.5) * kScale - 0.5, {}, kWidth * kScale, kHeight * kScale);
  cv::Mat big(kHeight * kScale, kWidth * kScale, CV_8UC1, cv::Scalar(90));
  const Eigen::Vector3d centre = -(pose.rotation().transpose() * pose.translation());
  std::vector<std::pair<double, int>> order;
  for (int f = 0; f < static_cast<int>(m.faces.size()); ++f) {
    const auto& v = m.faces[f];
    const Eigen::Vector3d n =
        (m.points[v[1]] - m.points[v[0]]).cross(m.points[v[2]] - m.points[v[0]]);
    if (n.dot(centre - m.points[v[0]]) <= 0) continue;
    double depth = 0;
    for (int i : v) depth += (pose * m.points[i]).z();
    order.emplace_back(-depth, f);
  }
  std::sort(order.begin(), order.end());
  constexpr int kShift = 4;  // fixed-point bits of the polygon vertices (1 << kShift = 16)
  for (const auto& [unused, f] : order) {
    std::vector<cv::Point> polygon;
    for (int i : m.faces[f]) {
      const Eigen::Vector2d p = fine.Project(pose * m.points[i]) * (1 << kShift);
      polygon.emplace_back(static_cast<int>(std::lround(p.x())),
                           static_cast<int>(std::lround(p.y())));
    }
    if (!textured || polygon.size() != 4) {
      cv::fillConvexPoly(big, polygon, cv::Scalar(110 + 25 * f), cv::LINE_8, kShift);
      continue;
    }
    std::vector<cv::Point2f> to;
    for (const cv::Point& q : polygon) to.emplace_back(q.x / 16.f, q.y / 16.f);
    const std::vector<cv::Point2f> from = {{0, 0}, {255, 0}, {255, 255}, {0, 255}};
    cv::Mat warped, mask = cv::Mat::zeros(big.size(), CV_8UC1);
    cv::warpPerspective(FaceTexture(f), warped, cv::getPerspectiveTransform(from, to), big.size());
    cv::fillConvexPoly(mask, polygon, cv::Scalar(255), cv::LINE_8, kShift);
    warped.copyTo(big, mask);
  }
  cv::Mat img;
  cv::resize(big, img, cv::Size(kWidth, kHeight), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.7);
  cv::Mat noise(img.size(), CV_16SC1);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0, 2);
  img.convertTo(img, CV_16SC1);
  img += noise;
  img.convertTo(img, CV_8UC1);
  return img;
}

inline double CornerErrorPx(const CadModel& m, const PinholeCamera& camera, const SE3& a, const SE3& b) {
  double sum = 0;
  for (const Eigen::Vector3d& x : m.points)
    sum += (camera.Project(a * x) - camera.Project(b * x)).norm();
  return sum / m.points.size();
}

}  // namespace vision::testing_box

#endif  // RECOGNITION_TESTS_VISION_TRACKING_RENDERED_BOX_H_
