#include "vision/geometry/pinhole_camera.h"

#include <cmath>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace vision {
namespace {

// Fixed-point iterations of Unproject: each step shrinks the error by a factor of roughly the
// distortion's slope (well below 1 on usual lenses), so it stops once a step moves less than
// kUnprojectTolerance (normalised units, 1e-11 px at f = 1000); kMaxUnprojectIterations bounds
// strong lenses far off axis, where the iteration converges slowly or not at all.
constexpr int kMaxUnprojectIterations = 100;
constexpr double kUnprojectTolerance = 1e-14;

absl::Status CheckFinite(const char* name, double value) {
  if (std::isfinite(value)) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(name, " must be finite, got ", value));
}

}  // namespace

absl::StatusOr<PinholeCamera> PinholeCamera::Create(double fx, double fy, double cx, double cy,
                                                    std::span<const double> distortion, int width,
                                                    int height) {
  // !(f > 0) also refuses NaN.
  if (!(fx > 0) || !std::isfinite(fx)) {
    return absl::InvalidArgumentError(absl::StrCat("fx must be finite and > 0, got ", fx));
  }
  if (!(fy > 0) || !std::isfinite(fy)) {
    return absl::InvalidArgumentError(absl::StrCat("fy must be finite and > 0, got ", fy));
  }
  if (absl::Status s = CheckFinite("cx", cx); !s.ok()) return s;
  if (absl::Status s = CheckFinite("cy", cy); !s.ok()) return s;
  if (distortion.size() != 0 && distortion.size() != 4 && distortion.size() != 5) {
    return absl::InvalidArgumentError(absl::StrCat(
        "distortion needs 0, 4 or 5 coefficients (k1 k2 p1 p2 [k3]), got ", distortion.size()));
  }
  PinholeCamera camera;
  static constexpr const char* kNames[] = {"k1", "k2", "p1", "p2", "k3"};
  for (size_t i = 0; i < distortion.size(); ++i) {
    if (absl::Status s = CheckFinite(kNames[i], distortion[i]); !s.ok()) return s;
    camera.distortion_[i] = distortion[i];
  }
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("image size must be > 0, got ", width, "x", height));
  }
  camera.fx_ = fx;
  camera.fy_ = fy;
  camera.cx_ = cx;
  camera.cy_ = cy;
  camera.width_ = width;
  camera.height_ = height;
  return camera;
}

Eigen::Vector2d PinholeCamera::Project(const Eigen::Vector3d& point) const {
  const auto [k1, k2, p1, p2, k3] = distortion_;
  const double x = point.x() / point.z(), y = point.y() / point.z();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return {fx_ * xd + cx_, fy_ * yd + cy_};
}

Eigen::Matrix<double, 2, 3> PinholeCamera::ProjectJacobian(const Eigen::Vector3d& point) const {
  const auto [k1, k2, p1, p2, k3] = distortion_;
  const double inv_z = 1 / point.z();
  const double x = point.x() * inv_z, y = point.y() * inv_z;
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double radial_d = k1 + r2 * (2 * k2 + 3 * r2 * k3);  // d radial / d r2
  // d (x'', y'') / d (x', y'): the distortion's Jacobian, r2 differentiated through 2x', 2y'.
  Eigen::Matrix2d distort;
  distort << radial + 2 * x * x * radial_d + 2 * p1 * y + 6 * p2 * x,
      2 * x * y * radial_d + 2 * p1 * x + 2 * p2 * y,  //
      2 * x * y * radial_d + 2 * p1 * x + 2 * p2 * y,
      radial + 2 * y * y * radial_d + 6 * p1 * y + 2 * p2 * x;
  // d (x', y') / d point.
  Eigen::Matrix<double, 2, 3> perspective;
  perspective << inv_z, 0, -x * inv_z,  //
      0, inv_z, -y * inv_z;
  return Eigen::Vector2d(fx_, fy_).asDiagonal() * distort * perspective;
}

Eigen::Vector2d PinholeCamera::Unproject(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d distorted((pixel.x() - cx_) / fx_, (pixel.y() - cy_) / fy_);
  if (!HasDistortion()) return distorted;
  const auto [k1, k2, p1, p2, k3] = distortion_;
  // x = (x'' - tangential(x)) / radial(x), as cv::undistortPoints iterates it.
  Eigen::Vector2d p = distorted;
  for (int i = 0; i < kMaxUnprojectIterations; ++i) {
    const double x = p.x(), y = p.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    // A negative radial factor lies beyond the fold of the lens model, where the pixel has no
    // preimage; cv::undistortPoints gives the distorted coordinates back there too.
    if (radial <= 0) return distorted;
    const Eigen::Vector2d tangential(2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                                     p1 * (r2 + 2 * y * y) + 2 * p2 * x * y);
    const Eigen::Vector2d next = (distorted - tangential) / radial;
    const double step = (next - p).lpNorm<Eigen::Infinity>();
    p = next;
    if (step < kUnprojectTolerance) break;
  }
  return p;
}

bool PinholeCamera::HasDistortion() const {
  for (double k : distortion_) {
    if (k != 0) return true;
  }
  return false;
}

}  // namespace vision
