#include "vision/planar/planar_pose.h"

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "absl/strings/str_cat.h"

namespace vision {

namespace {

// Twice the signed area of the triangle a b c.
double Cross(const Point2d& a, const Point2d& b, const Point2d& c) {
  return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

// Whether no 3 of the 4 points are (nearly) collinear, relative to their spread.
bool GeneralPosition(const std::array<Point2d, 4>& p) {
  double spread = 0;
  for (int i = 0; i < 4; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      spread = std::max(spread, std::hypot(p[i].x - p[j].x, p[i].y - p[j].y));
    }
  }
  const double min_area = 1e-3 * spread * spread;
  for (int i = 0; i < 4; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      for (int k = j + 1; k < 4; ++k) {
        if (!(std::abs(Cross(p[i], p[j], p[k])) > min_area)) return false;
      }
    }
  }
  return true;
}

struct Correspondences {
  std::vector<Eigen::Vector3d> object;
  std::vector<Eigen::Vector2d> pixel;
};

// Root mean square reprojection error, or infinity when a point is not in front of the camera.
double RmsError(const SE3& pose, const Correspondences& c, const PinholeCamera& camera) {
  double sum = 0;
  for (size_t i = 0; i < c.object.size(); ++i) {
    const Eigen::Vector3d p = pose * c.object[i];
    if (!(p.z() > 0)) return std::numeric_limits<double>::infinity();
    sum += (camera.Project(p) - c.pixel[i]).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(c.object.size()));
}

// Levenberg-damped Gauss-Newton on the reprojection error, the update applied on the left:
// T <- exp(xi^) T, whose Jacobian at a camera-frame point p is dproject/dp [I, -p^].
SE3 Refine(SE3 pose, const Correspondences& c, const PinholeCamera& camera, int iterations) {
  double cost = RmsError(pose, c, camera);
  double damping = 1e-6;
  for (int it = 0; it < iterations && std::isfinite(cost); ++it) {
    Matrix6d normal = Matrix6d::Zero();
    Vector6d gradient = Vector6d::Zero();
    for (size_t i = 0; i < c.object.size(); ++i) {
      const Eigen::Vector3d p = pose * c.object[i];
      Eigen::Matrix<double, 3, 6> dp;
      dp << Eigen::Matrix3d::Identity(), -Hat(p);
      const Eigen::Matrix<double, 2, 6> j = camera.ProjectJacobian(p) * dp;
      const Eigen::Vector2d r = camera.Project(p) - c.pixel[i];
      normal += j.transpose() * j;
      gradient += j.transpose() * r;
    }
    bool improved = false;
    while (damping < 1e6) {
      Matrix6d damped = normal;
      damped.diagonal() *= 1 + damping;
      const Vector6d step = -damped.ldlt().solve(gradient);
      const SE3 candidate = SE3::Exp(step) * pose;
      const double candidate_cost = RmsError(candidate, c, camera);
      if (candidate_cost <= cost) {
        improved = cost - candidate_cost > 1e-12 * (1 + cost);
        pose = candidate;
        cost = candidate_cost;
        damping = std::max(1e-9, damping / 10);
        break;
      }
      damping *= 10;
    }
    if (!improved) break;
  }
  return pose;
}

}  // namespace

absl::Status CheckPlanarCadPoints(const PlanarModel& model) {
  return PlanarObjectFrame::Create(model).status();
}

absl::StatusOr<PlanarObjectFrame> PlanarObjectFrame::Create(const PlanarModel& model) {
  PlanarObjectFrame frame;
  if (model.image_points.empty() && model.cad_points.empty()) {
    if (!(model.width_m > 0) || model.image_width <= 0 || model.image_height <= 0) {
      return absl::InvalidArgumentError("the model has no metric size (width_m) to place it by");
    }
    // Metres per model pixel; the image spans [0, width] x [0, height] pixels.
    const double s = model.width_m / model.image_width;
    const double w = model.image_width, h = model.image_height;
    frame.pixel_to_plane_ << s, 0, -s * w / 2, 0, s, -s * h / 2, 0, 0, 1;
    frame.origin_ = Eigen::Vector3d::Zero();
    frame.axis_a_ = Eigen::Vector3d::UnitX();
    frame.axis_b_ = Eigen::Vector3d::UnitY();
    frame.anchor_pixels_ = {Point2d{0, 0}, Point2d{w, 0}, Point2d{w, h}, Point2d{0, h}};
    for (int i = 0; i < 4; ++i) frame.anchor_points_[i] = frame.ToObject(frame.anchor_pixels_[i]);
    return frame;
  }
  if (model.image_points.size() != 4 || model.cad_points.size() != 4) {
    return absl::InvalidArgumentError(absl::StrCat(
        "image_points and cad_points must both have 4 points, got ", model.image_points.size(),
        " and ", model.cad_points.size()));
  }
  std::array<Eigen::Vector3d, 4> cad;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (int i = 0; i < 4; ++i) {
    cad[i] = {model.cad_points[i].x, model.cad_points[i].y, model.cad_points[i].z};
    centroid += cad[i] / 4;
  }
  Eigen::Matrix<double, 4, 3> centred;
  double extent = 0;
  for (int i = 0; i < 4; ++i) {
    centred.row(i) = (cad[i] - centroid).transpose();
    for (int j = 0; j < i; ++j) extent = std::max(extent, (cad[i] - cad[j]).norm());
  }
  const Eigen::JacobiSVD<Eigen::Matrix<double, 4, 3>> svd(centred, Eigen::ComputeFullV);
  const Eigen::Vector3d normal = svd.matrixV().col(2);
  double off_plane = 0;
  for (int i = 0; i < 4; ++i) {
    off_plane = std::max(off_plane, std::abs(normal.dot(cad[i] - centroid)));
  }
  if (!(extent > 0) || off_plane > 0.01 * extent) {
    return absl::InvalidArgumentError(absl::StrCat(
        "cad_points must lie on one plane (they show a planar face): the farthest is ", off_plane,
        " m off the best plane, over 1 % of their extent ", extent, " m"));
  }
  frame.origin_ = centroid;
  frame.axis_a_ = svd.matrixV().col(0);
  frame.axis_b_ = svd.matrixV().col(1);
  std::array<Point2d, 4> plane, image;
  for (int i = 0; i < 4; ++i) {
    plane[i] = {frame.axis_a_.dot(cad[i] - centroid), frame.axis_b_.dot(cad[i] - centroid)};
    image[i] = model.image_points[i];
  }
  if (!GeneralPosition(plane)) {
    return absl::InvalidArgumentError("cad_points must be 4 points with no 3 on a line");
  }
  if (!GeneralPosition(image)) {
    return absl::InvalidArgumentError("image_points must be 4 points with no 3 on a line");
  }
  std::array<Eigen::Vector2d, 4> from, to;
  for (int i = 0; i < 4; ++i) {
    from[i] = {image[i].x, image[i].y};
    to[i] = {plane[i].x, plane[i].y};
  }
  frame.pixel_to_plane_ = FourPointHomography(from, to);
  frame.anchor_pixels_ = image;
  frame.anchor_points_ = cad;
  return frame;
}

Eigen::Vector3d PlanarObjectFrame::ToObject(const Point2d& model_pixel) const {
  const Eigen::Vector3d q = pixel_to_plane_ * Eigen::Vector3d(model_pixel.x, model_pixel.y, 1);
  return origin_ + axis_a_ * (q.x() / q.z()) + axis_b_ * (q.y() / q.z());
}

absl::StatusOr<PlanarPose> EstimatePlanarPose(const PlanarObjectFrame& frame,
                                              const PlanarDetection& detection,
                                              const PinholeCamera& camera,
                                              const PlanarPoseOptions& options) {
  if (detection.inlier_model.size() < 4 ||
      detection.inlier_model.size() != detection.inlier_scene.size()) {
    return absl::FailedPreconditionError("the detection has fewer than 4 inliers to place it by");
  }
  Correspondences inliers;
  for (size_t i = 0; i < detection.inlier_model.size(); ++i) {
    inliers.object.push_back(frame.ToObject(detection.inlier_model[i]));
    inliers.pixel.emplace_back(detection.inlier_scene[i].x, detection.inlier_scene[i].y);
  }
  std::vector<cv::Point3d> anchor_object;
  std::vector<cv::Point2d> anchor_image;
  for (int i = 0; i < 4; ++i) {
    Point2d scene;
    if (!Apply(detection.homography, frame.anchor_pixels()[i], &scene)) {
      return absl::FailedPreconditionError("the homography maps an anchor point to infinity");
    }
    const Eigen::Vector3d& p = frame.anchor_points()[i];
    anchor_object.emplace_back(p.x(), p.y(), p.z());
    anchor_image.emplace_back(scene.x, scene.y);
  }
  const cv::Matx33d k(camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
  const std::array<double, 5>& d = camera.distortion();
  const cv::Mat distortion = (cv::Mat_<double>(1, 5) << d[0], d[1], d[2], d[3], d[4]);
  std::vector<cv::Mat> rvecs, tvecs;
  cv::solvePnPGeneric(anchor_object, anchor_image, k, distortion, rvecs, tvecs, false,
                      cv::SOLVEPNP_IPPE);

  PlanarPose best;
  best.rms_px = std::numeric_limits<double>::infinity();
  best.alternative_rms_px = std::numeric_limits<double>::infinity();
  for (size_t s = 0; s < rvecs.size(); ++s) {
    Eigen::Vector3d rvec, tvec;
    cv::cv2eigen(rvecs[s], rvec);
    cv::cv2eigen(tvecs[s], tvec);
    const SE3 refined =
        Refine(SE3(ExpSO3(rvec), tvec), inliers, camera, options.refine_iterations);
    const double rms = RmsError(refined, inliers, camera);
    if (rms < best.rms_px) {
      best.alternative_rms_px = best.rms_px;
      best.camera_from_object = refined;
      best.rms_px = rms;
    } else {
      best.alternative_rms_px = std::min(best.alternative_rms_px, rms);
    }
  }
  if (!std::isfinite(best.rms_px)) {
    return absl::FailedPreconditionError("no pose puts the object in front of the camera");
  }
  best.points = static_cast<int>(inliers.object.size());
  return best;
}

absl::StatusOr<std::optional<PlanarPose>> FindPlanarPose(const PlanarCatalogue& catalogue,
                                                         int entry,
                                                         const PlanarObjectFrame& frame,
                                                         const PinholeCamera& camera,
                                                         const cv::Mat& gray,
                                                         const StopRequested& stop) {
  PlanarOptions options;
  options.descriptor = catalogue.descriptor();
  absl::StatusOr<PlanarRecognition> found = RecognizePlanar(catalogue, gray, options, stop);
  if (!found.ok()) return found.status();
  for (const PlanarDetection& d : found->detections) {
    if (!d.present || d.entry != entry) continue;
    absl::StatusOr<PlanarPose> pose = EstimatePlanarPose(frame, d, camera);
    if (pose.ok()) return *pose;
  }
  return std::nullopt;
}

}  // namespace vision
