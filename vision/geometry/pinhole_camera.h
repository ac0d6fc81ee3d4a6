// A pinhole camera with OpenCV-order lens distortion (k1, k2, p1, p2, k3), as cv::projectPoints and
// the proto's CameraIntrinsics define it. Pixel coordinates: origin at the top-left pixel's centre.
#ifndef RECOGNITION_VISION_GEOMETRY_PINHOLE_CAMERA_H_
#define RECOGNITION_VISION_GEOMETRY_PINHOLE_CAMERA_H_

#include <array>
#include <span>

#include <Eigen/Core>

#include "absl/status/statusor.h"

namespace vision {

class PinholeCamera {
 public:
  // INVALID_ARGUMENT unless fx, fy > 0, every value finite, and `distortion` has 0, 4 or 5
  // coefficients (missing ones are 0). width, height: the image size, > 0.
  static absl::StatusOr<PinholeCamera> Create(double fx, double fy, double cx, double cy,
                                              std::span<const double> distortion, int width,
                                              int height);

  // Pixel of a camera-frame point (z > 0 expected; callers check z themselves).
  Eigen::Vector2d Project(const Eigen::Vector3d& point) const;
  // d Project / d point, 2x3, distortion included.
  Eigen::Matrix<double, 2, 3> ProjectJacobian(const Eigen::Vector3d& point) const;
  // Undistorted normalised coordinates (x/z, y/z) of a pixel: the inverse of the distortion by
  // fixed-point iteration, as cv::undistortPoints, until a step moves less than 1e-14 (at most 100
  // steps; within ~1e-14 of the truth over usual lenses' images). Where the radial factor turns
  // <= 0 (beyond the lens model's fold, no preimage) it gives back the pixel's normalised
  // coordinates without undistorting them, as OpenCV does.
  Eigen::Vector2d Unproject(const Eigen::Vector2d& pixel) const;

  bool HasDistortion() const;
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const std::array<double, 5>& distortion() const { return distortion_; }  // k1 k2 p1 p2 k3
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  PinholeCamera() = default;
  double fx_ = 0, fy_ = 0, cx_ = 0, cy_ = 0;
  std::array<double, 5> distortion_{};
  int width_ = 0, height_ = 0;
};

}  // namespace vision

#endif  // RECOGNITION_VISION_GEOMETRY_PINHOLE_CAMERA_H_
