// Rigid motions as Lie groups, written like the math (Barfoot, "State Estimation for Robotics", and
// Sophus): SO(3) rotations and SE(3) poses with exp, log, hat, vee and the adjoint. A twist is
// xi = (rho, phi): translation part first, rotation part second, as Sophus orders it.
#ifndef RECOGNITION_VISION_GEOMETRY_SE3_H_
#define RECOGNITION_VISION_GEOMETRY_SE3_H_

#include <Eigen/Core>

namespace vision {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// phi^: the skew matrix with Hat(a) * b = a x b.
Eigen::Matrix3d Hat(const Eigen::Vector3d& phi);
// The inverse of Hat; reads the skew part of any 3x3.
Eigen::Vector3d Vee(const Eigen::Matrix3d& phi_hat);

// Rodrigues: exp(phi^) for a rotation vector (axis * angle), exact near 0.
Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& phi);
// The rotation vector of R, with angle in [0, pi]; stable near 0 and near pi. R must be a rotation.
Eigen::Vector3d LogSO3(const Eigen::Matrix3d& rotation);
// Left Jacobian of SO(3), J(phi), and its inverse: exp((phi + d)^) ~ exp((J d)^) exp(phi^).
Eigen::Matrix3d LeftJacobianSO3(const Eigen::Vector3d& phi);
Eigen::Matrix3d LeftJacobianInverseSO3(const Eigen::Vector3d& phi);

// A rigid motion p' = R p + t. Here always "camera from object" unless a name says otherwise.
class SE3 {
 public:
  SE3() : rotation_(Eigen::Matrix3d::Identity()), translation_(Eigen::Vector3d::Zero()) {}
  // `rotation` must be a rotation matrix (orthonormal, det +1); it is not re-orthonormalised.
  SE3(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation)
      : rotation_(rotation), translation_(translation) {}

  // exp(xi^) with xi = (rho, phi): R = ExpSO3(phi), t = J(phi) rho.
  static SE3 Exp(const Vector6d& xi);
  // The inverse of Exp.
  Vector6d Log() const;
  // xi^: the 4x4 matrix of the twist, [phi^ rho; 0 0].
  static Eigen::Matrix4d Hat(const Vector6d& xi);
  // Adjoint: T exp(xi^) T^-1 = exp((Ad_T xi)^); [R, t^ R; 0, R] for this ordering.
  Matrix6d Adjoint() const;

  SE3 Inverse() const;
  SE3 operator*(const SE3& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return rotation_ * point + translation_;
  }
  Eigen::Matrix4d Matrix() const;

  const Eigen::Matrix3d& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation() const { return translation_; }

 private:
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d translation_;
};

// The nearest rotation (in Frobenius norm) to any 3x3, by SVD; for poses read from files and wires.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m);

// Angle of R_a^T R_b in degrees, in [0, 180].
double RotationDistanceDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// camera_from_object rotation of a camera on the unit direction `d` from the object's origin,
// looking at it (its z toward the origin, its x level with the object's z axis, or with x when d
// is within 26 degrees of z), then turned by `roll` radians about its optical axis.
Eigen::Matrix3d LookAtRotation(const Eigen::Vector3d& d, double roll);

}  // namespace vision

#endif  // RECOGNITION_VISION_GEOMETRY_SE3_H_
