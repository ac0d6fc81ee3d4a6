#include "vision/geometry/se3.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <iterator>
#include <numbers>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace vision {
namespace {

// Below this angle each coefficient is its Taylor series in theta^2 through theta^8, whose first
// omitted term is under 3e-18 of the sum there. Above it the closed forms; those that cancel (c,
// and e of the inverse Jacobian) lose up to ~3e-13 of themselves at the switch, but they scale
// K^2 terms smaller by theta than the K terms, so every entry of R, J and J^-1 stays within ~40
// ulp of its own size (not just of 1), however small the angle.
constexpr double kSeriesAngle = 0.1;

double Polynomial(double x, std::initializer_list<double> coefficients) {
  double sum = 0;
  for (auto it = std::rbegin(coefficients); it != std::rend(coefficients); ++it) {
    sum = sum * x + *it;
  }
  return sum;
}

// The scalar functions of theta = |phi| in exp(phi^) = I + a K + b K^2 and J = I + b K + c K^2,
// with K = phi^.
struct Coefficients {
  double a;  // sin(theta) / theta
  double b;  // (1 - cos(theta)) / theta^2
  double c;  // (theta - sin(theta)) / theta^3
};

Coefficients CoefficientsOf(double theta) {
  const double t2 = theta * theta;
  if (theta < kSeriesAngle) {
    return {Polynomial(t2, {1, -1.0 / 6, 1.0 / 120, -1.0 / 5040, 1.0 / 362880}),
            Polynomial(t2, {1.0 / 2, -1.0 / 24, 1.0 / 720, -1.0 / 40320, 1.0 / 3628800}),
            Polynomial(t2, {1.0 / 6, -1.0 / 120, 1.0 / 5040, -1.0 / 362880, 1.0 / 39916800})};
  }
  const double a = std::sin(theta) / theta;
  // 1 - cos cancels for small theta; 2 sin^2(theta/2) is the same value without cancellation.
  const double half_sinc = std::sin(theta / 2) / (theta / 2);
  return {a, 0.5 * half_sinc * half_sinc, (1 - a) / t2};
}

}  // namespace

Eigen::Matrix3d Hat(const Eigen::Vector3d& phi) {
  Eigen::Matrix3d m;
  m << 0, -phi.z(), phi.y(),  //
      phi.z(), 0, -phi.x(),   //
      -phi.y(), phi.x(), 0;
  return m;
}

Eigen::Vector3d Vee(const Eigen::Matrix3d& phi_hat) {
  return 0.5 * Eigen::Vector3d(phi_hat(2, 1) - phi_hat(1, 2), phi_hat(0, 2) - phi_hat(2, 0),
                               phi_hat(1, 0) - phi_hat(0, 1));
}

Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& phi) {
  const Coefficients k = CoefficientsOf(phi.norm());
  const Eigen::Matrix3d hat = Hat(phi);
  return Eigen::Matrix3d::Identity() + k.a * hat + k.b * hat * hat;
}

Eigen::Vector3d LogSO3(const Eigen::Matrix3d& rotation) {
  // R = cos I + sin u^ + (1 - cos) u u^T: the skew part gives sin * u, the trace gives cos.
  const double cos_theta = std::clamp((rotation.trace() - 1) / 2, -1.0, 1.0);
  const Eigen::Vector3d sin_axis = Vee(rotation);
  const double theta = std::atan2(sin_axis.norm(), cos_theta);
  if (cos_theta >= 0) {
    // theta <= pi/2: theta / sin(theta) has no cancellation, and the skew part holds every digit
    // of a small rotation where the trace has only 1 + O(theta^2).
    if (theta == 0) return Eigen::Vector3d::Zero();
    return theta / std::sin(theta) * sin_axis;
  }
  // Near pi sin theta vanishes and the skew part loses the axis. The symmetric part
  // (R + R^T)/2 - cos I = (1 - cos) u u^T, with 1 - cos >= 1 here, keeps it: its column with the
  // largest diagonal is the best conditioned multiple of u. The skew part still gives the sign.
  const Eigen::Matrix3d outer =
      0.5 * (rotation + rotation.transpose()) - cos_theta * Eigen::Matrix3d::Identity();
  int i = 0;
  outer.diagonal().maxCoeff(&i);
  Eigen::Vector3d axis = outer.col(i).normalized();
  if (axis.dot(sin_axis) < 0) axis = -axis;
  return theta * axis;
}

Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& phi) {
  const Coefficients k = CoefficientsOf(phi.norm());
  const Eigen::Matrix3d hat = Hat(phi);
  return Eigen::Matrix3d::Identity() + k.b * hat + k.c * hat * hat;
}

Eigen::Matrix3d LeftJacobianInverseSO3(const Eigen::Vector3d& phi) {
  // J^-1 = I - K/2 + e K^2 with e = (1 - (theta/2) cot(theta/2)) / theta^2, finite up to 2 pi.
  const double theta = phi.norm();
  const double t2 = theta * theta;
  // Its series has Bernoulli numbers: |B_2k| / (2k)! for theta^(2k-2).
  const double e =
      theta < kSeriesAngle
          ? Polynomial(t2, {1.0 / 12, 1.0 / 720, 1.0 / 30240, 1.0 / 1209600, 1.0 / 47900160})
          : (1 - theta / 2 * std::cos(theta / 2) / std::sin(theta / 2)) / t2;
  const Eigen::Matrix3d hat = Hat(phi);
  return Eigen::Matrix3d::Identity() - 0.5 * hat + e * hat * hat;
}

SE3 SE3::Exp(const Vector6d& xi) {
  const Eigen::Vector3d phi = xi.tail<3>();
  return SE3(ExpSO3(phi), LeftJacobianSO3(phi) * xi.head<3>());
}

Vector6d SE3::Log() const {
  const Eigen::Vector3d phi = LogSO3(rotation_);
  Vector6d xi;
  xi << LeftJacobianInverseSO3(phi) * translation_, phi;
  return xi;
}

Eigen::Matrix4d SE3::Hat(const Vector6d& xi) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
  m.topLeftCorner<3, 3>() = vision::Hat(xi.tail<3>());
  m.topRightCorner<3, 1>() = xi.head<3>();
  return m;
}

Matrix6d SE3::Adjoint() const {
  Matrix6d ad;
  ad << rotation_, vision::Hat(translation_) * rotation_,  //
      Eigen::Matrix3d::Zero(), rotation_;
  return ad;
}

SE3 SE3::Inverse() const {
  const Eigen::Matrix3d rt = rotation_.transpose();
  return SE3(rt, -(rt * translation_));
}

SE3 SE3::operator*(const SE3& other) const {
  return SE3(rotation_ * other.rotation_, rotation_ * other.translation_ + translation_);
}

Eigen::Matrix4d SE3::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_;
  m.topRightCorner<3, 1>() = translation_;
  return m;
}

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  // Orthogonal Procrustes: U V^T, with the smallest singular direction flipped when that would be
  // a reflection (det -1).
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d signs(1, 1, (svd.matrixU() * svd.matrixV().transpose()).determinant());
  return svd.matrixU() * signs.asDiagonal() * svd.matrixV().transpose();
}

double RotationDistanceDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // atan2 of sin and cos: acos alone loses half the digits near 0 and near 180 degrees.
  const Eigen::Matrix3d relative = a.transpose() * b;
  const double radians = std::atan2(Vee(relative).norm(), (relative.trace() - 1) / 2);
  return radians * 180 / std::numbers::pi;
}

Eigen::Matrix3d LookAtRotation(const Eigen::Vector3d& d, double roll) {
  const Eigen::Vector3d z = -d;
  const Eigen::Vector3d up =
      std::abs(z.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x = up.cross(z).normalized();
  Eigen::Matrix3d r;
  r.row(0) = x;
  r.row(1) = z.cross(x);
  r.row(2) = z;
  return ExpSO3(Eigen::Vector3d(0, 0, roll)) * r;
}

}  // namespace vision
