#include "vision/geometry/se3.h"

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <gtest/gtest.h>

namespace vision {
namespace {

constexpr double kPi = std::numbers::pi;

// Angles where the formulas change branch or lose digits: 0, deep in the series' range, its edge
// at 0.1, the Log's switch at pi/2, and the approach to pi.
const std::vector<double> kAngles = {
    0, 1e-12, 1e-9, 1e-5, 1e-3, 0.1 * (1 - 1e-9), 0.1, 0.1 * (1 + 1e-9), 0.3, 1.0,
    kPi / 2 * (1 - 1e-9), kPi / 2 * (1 + 1e-9), 2.5, 3.0, kPi - 1e-4, kPi - 1e-7, kPi - 1e-12};

Eigen::Vector3d RandomAxis(std::mt19937& rng) {
  std::normal_distribution<double> normal;
  return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
}

// Rotation vectors over kAngles, each about several random axes, plus random angles: uniform in
// [0, pi) and log-uniform in [1e-6, 1).
std::vector<Eigen::Vector3d> TestRotationVectors() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(0, kPi), exponent(-6, 0);
  std::vector<Eigen::Vector3d> phis;
  for (double a : kAngles) {
    for (int i = 0; i < 4; ++i) phis.push_back(a * RandomAxis(rng));
  }
  for (int i = 0; i < 200; ++i) {
    phis.push_back(angle(rng) * RandomAxis(rng));
    phis.push_back(std::pow(10.0, exponent(rng)) * RandomAxis(rng));
  }
  return phis;
}

std::vector<Vector6d> TestTwists() {
  std::mt19937 rng(11);
  std::normal_distribution<double> normal(0, 2);
  std::vector<Vector6d> xis;
  for (const Eigen::Vector3d& phi : TestRotationVectors()) {
    Vector6d xi;
    xi << normal(rng), normal(rng), normal(rng), phi;
    xis.push_back(xi);
  }
  return xis;
}

// sum m^n / n!: little cancellation for the norms used here (at most pi), so a reference to
// ~1e-15.
Eigen::Matrix4d ExpSeries(const Eigen::Matrix4d& m) {
  Eigen::Matrix4d sum = Eigen::Matrix4d::Identity(), term = Eigen::Matrix4d::Identity();
  for (int n = 1; n < 60; ++n) {
    term = term * m / n;
    sum += term;
  }
  return sum;
}

double MaxAbs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

// The largest error of an entry of `actual` in units of |reference entry| + size^2. Near zero the
// entries off the diagonal are ~size and exact to the last digit (they are not 1 + something),
// so this is relative there; the size^2 floor covers entries where the series' terms cancel.
double EntryError(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& reference, double size) {
  return ((actual - reference).cwiseAbs().array() / (reference.cwiseAbs().array() + size * size))
      .maxCoeff();
}

TEST(Hat, VeeInvertsIt) {
  const Eigen::Vector3d a(0.3, -1.2, 2.5);
  EXPECT_EQ(Vee(Hat(a)), a);
  EXPECT_EQ(Hat(a).transpose(), -Hat(a));
}

TEST(Hat, MultiplyingIsTheCrossProduct) {
  const Eigen::Vector3d a(0.3, -1.2, 2.5), b(-0.7, 0.4, 1.9);
  EXPECT_LT(MaxAbs(Hat(a) * b - a.cross(b)), 1e-15);
}

TEST(Vee, ReadsTheSkewPartOfAnyMatrix) {
  const Eigen::Vector3d a(0.3, -1.2, 2.5);
  const Eigen::Matrix3d m = Eigen::Matrix3d::Random();
  EXPECT_LT(MaxAbs(Vee(Hat(a) + m + m.transpose()) - a), 1e-15);
}

TEST(ExpSO3, EqualsTheMatrixExponential) {
  for (const Eigen::Vector3d& phi : TestRotationVectors()) {
    Vector6d xi;
    xi << 0, 0, 0, phi;
    const Eigen::Matrix3d reference = ExpSeries(SE3::Hat(xi)).topLeftCorner<3, 3>();
    EXPECT_LT(EntryError(ExpSO3(phi), reference, phi.norm()), 2e-15) << phi.transpose();
  }
}

TEST(ExpSO3, IsARotation) {
  for (const Eigen::Vector3d& phi : TestRotationVectors()) {
    const Eigen::Matrix3d r = ExpSO3(phi);
    EXPECT_LT(MaxAbs(r.transpose() * r - Eigen::Matrix3d::Identity()), 1e-14);
    EXPECT_NEAR(r.determinant(), 1, 1e-14);
  }
}

TEST(LogSO3, InvertsExp) {
  for (const Eigen::Vector3d& phi : TestRotationVectors()) {
    const Eigen::Vector3d back = LogSO3(ExpSO3(phi));
    // Relative to the angle near 0, where Log must keep every digit of a tiny rotation.
    EXPECT_LT((back - phi).norm(), 2e-15 * std::max(phi.norm(), 1e-12)) << phi.transpose();
  }
}

TEST(LogSO3, HalfTurnsGiveAnglePi) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 1, 0).normalized();
  for (const Eigen::Matrix3d& r :
       {Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal()),
        Eigen::Matrix3d(2 * axis * axis.transpose() - Eigen::Matrix3d::Identity())}) {
    const Eigen::Vector3d phi = LogSO3(r);
    EXPECT_NEAR(phi.norm(), kPi, 1e-15);
    EXPECT_LT(MaxAbs(ExpSO3(phi) - r), 1e-15);
  }
}

TEST(LeftJacobianSO3, EqualsItsSeries) {
  // J = sum (phi^)^n / (n + 1)!
  for (const Eigen::Vector3d& phi : TestRotationVectors()) {
    Eigen::Matrix3d sum = Eigen::Matrix3d::Identity(), power = Eigen::Matrix3d::Identity();
    double factorial = 1;
    for (int n = 1; n < 60; ++n) {
      power = power * Hat(phi);
      factorial *= n + 1;
      sum += power / factorial;
    }
    EXPECT_LT(EntryError(LeftJacobianSO3(phi), sum, phi.norm()), 1e-14) << phi.transpose();
  }
}

TEST(LeftJacobianSO3, MatchesFiniteDifferencesOfExp) {
  // exp((phi + d)^) exp(phi^)^T ~ exp((J d)^): column i of J is the central difference of
  // Log(exp((phi + h e_i)^) exp(phi^)^T).
  constexpr double kStep = 1e-5;
  for (double angle : {0.0, 1e-9, 1e-3, 0.7, 2.0, 3.0}) {
    const Eigen::Vector3d phi = angle * Eigen::Vector3d(0.2, -0.5, 0.8).normalized();
    const Eigen::Matrix3d rt = ExpSO3(phi).transpose();
    Eigen::Matrix3d numeric;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d d = kStep * Eigen::Vector3d::Unit(i);
      numeric.col(i) = (LogSO3(ExpSO3(phi + d) * rt) - LogSO3(ExpSO3(phi - d) * rt)) / (2 * kStep);
    }
    EXPECT_LT(MaxAbs(numeric - LeftJacobianSO3(phi)), 1e-9) << angle;
  }
}

TEST(LeftJacobianInverseSO3, InvertsTheJacobian) {
  for (const Eigen::Vector3d& phi : TestRotationVectors()) {
    EXPECT_LT(
        MaxAbs(LeftJacobianInverseSO3(phi) * LeftJacobianSO3(phi) - Eigen::Matrix3d::Identity()),
        4e-15)
        << phi.transpose();
  }
}

TEST(SE3, ExpEqualsTheMatrixExponentialOfHat) {
  std::mt19937 rng(3);
  std::normal_distribution<double> normal(0, 0.3);
  for (int i = 0; i < 100; ++i) {
    Vector6d xi;
    for (int j = 0; j < 6; ++j) xi[j] = normal(rng);
    if (i < 10) xi *= std::pow(10.0, -i - 3);  // down to 1e-12
    EXPECT_LT(EntryError(SE3::Exp(xi).Matrix(), ExpSeries(SE3::Hat(xi)), xi.norm()), 2e-15)
        << xi.transpose();
  }
}

TEST(SE3, LogInvertsExp) {
  for (const Vector6d& xi : TestTwists()) {
    const Vector6d back = SE3::Exp(xi).Log();
    EXPECT_LT(MaxAbs(back - xi), 4e-15 * std::max(xi.norm(), 1.0)) << xi.transpose();
  }
}

TEST(SE3, ExpInvertsLog) {
  for (const Vector6d& xi : TestTwists()) {
    const SE3 t = SE3::Exp(xi);
    EXPECT_LT(MaxAbs(SE3::Exp(t.Log()).Matrix() - t.Matrix()), 1e-14) << xi.transpose();
  }
  // A half turn: Log may pick either sign of the axis, Exp must give the same motion back.
  const SE3 half_turn(Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal()),
                      Eigen::Vector3d(0.5, 2, -1));
  EXPECT_LT(MaxAbs(SE3::Exp(half_turn.Log()).Matrix() - half_turn.Matrix()), 1e-14);
}

TEST(SE3, ExpOfNegatedTwistIsTheInverse) {
  for (const Vector6d& xi : TestTwists()) {
    EXPECT_LT(MaxAbs(SE3::Exp(-xi).Matrix() - SE3::Exp(xi).Inverse().Matrix()), 1e-14);
    EXPECT_LT(MaxAbs((SE3::Exp(xi) * SE3::Exp(-xi)).Matrix() - Eigen::Matrix4d::Identity()), 1e-14);
  }
}

TEST(SE3, AdjointConjugatesTwists) {
  // T exp(xi^) T^-1 = exp((Ad_T xi)^)
  const std::vector<Vector6d> xis = TestTwists();
  for (size_t i = 0; i + 1 < xis.size(); ++i) {
    const SE3 t = SE3::Exp(xis[i]);
    const Vector6d xi = 0.5 * xis[i + 1];
    const Eigen::Matrix4d lhs = (t * SE3::Exp(xi) * t.Inverse()).Matrix();
    EXPECT_LT(MaxAbs(lhs - SE3::Exp(t.Adjoint() * xi).Matrix()), 1e-13) << i;
  }
}

TEST(SE3, ActsOnPointsAsItsMatrix) {
  Vector6d xi;
  xi << 0.1, -0.4, 2.0, 0.3, 0.2, -0.9;
  const SE3 t = SE3::Exp(xi);
  const Eigen::Vector3d p(1.5, -2, 0.25);
  const Eigen::Vector4d homogeneous(p.x(), p.y(), p.z(), 1);
  EXPECT_LT(MaxAbs(t * p - (t.Matrix() * homogeneous).head<3>()), 1e-15);
  EXPECT_LT(MaxAbs(t.Inverse() * (t * p) - p), 1e-15);
}

TEST(NearestRotation, RecoversAPerturbedRotation) {
  const Eigen::Matrix3d r = ExpSO3(Eigen::Vector3d(0.4, -1.1, 0.6));
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 1e-4);
  Eigen::Matrix3d perturbed = r;
  for (int i = 0; i < 9; ++i) perturbed(i) += noise(rng);
  const Eigen::Matrix3d nearest = NearestRotation(perturbed);
  EXPECT_LT(MaxAbs(nearest.transpose() * nearest - Eigen::Matrix3d::Identity()), 1e-14);
  EXPECT_NEAR(nearest.determinant(), 1, 1e-14);
  EXPECT_LT(MaxAbs(nearest - r), 3e-4);
  // Closer to the input than the rotation it was perturbed from.
  EXPECT_LT((nearest - perturbed).norm(), (r - perturbed).norm());
  EXPECT_LT(MaxAbs(NearestRotation(r) - r), 1e-14);
}

TEST(NearestRotation, NeverReturnsAReflection) {
  const Eigen::Matrix3d reflection = Eigen::Vector3d(1, 1, -1).asDiagonal();
  const Eigen::Matrix3d nearest = NearestRotation(reflection);
  EXPECT_NEAR(nearest.determinant(), 1, 1e-14);
  EXPECT_LT(MaxAbs(nearest.transpose() * nearest - Eigen::Matrix3d::Identity()), 1e-14);
}

TEST(RotationDistanceDeg, KnownAngles) {
  const Eigen::Matrix3d r = ExpSO3(Eigen::Vector3d(0.4, -1.1, 0.6));
  const Eigen::Vector3d axis = Eigen::Vector3d(2, -1, 3).normalized();
  EXPECT_NEAR(RotationDistanceDeg(r, r), 0, 1e-12);
  EXPECT_NEAR(RotationDistanceDeg(r, r * ExpSO3(kPi / 2 * axis)), 90, 1e-12);
  EXPECT_NEAR(RotationDistanceDeg(r * ExpSO3(kPi / 2 * axis), r), 90, 1e-12);
  EXPECT_NEAR(RotationDistanceDeg(r, r * ExpSO3(kPi * axis)), 180, 1e-12);
  // atan2 keeps small angles that acos of a cosine near 1 would round to 0.
  EXPECT_NEAR(RotationDistanceDeg(r, r * ExpSO3(1e-9 * axis)), 1e-9 * 180 / kPi, 1e-13);
}

TEST(LookAtRotation, PointsTheOpticalAxisAtTheOriginAndRollsAboutIt) {
  for (const Eigen::Vector3d& d :
       {Eigen::Vector3d(1, 2, -0.5).normalized(), Eigen::Vector3d(0, 0, 1),
        Eigen::Vector3d(0.1, 0, -1).normalized()}) {
    const Eigen::Matrix3d r = LookAtRotation(d, 0.7);
    EXPECT_LT(MaxAbs(r.transpose() * r - Eigen::Matrix3d::Identity()), 1e-14);
    EXPECT_NEAR(r.determinant(), 1, 1e-14);
    // The direction to the origin is the camera's +z.
    EXPECT_LT((r * -d - Eigen::Vector3d::UnitZ()).norm(), 1e-14);
    // Roll turns the image about the optical axis and nothing else.
    EXPECT_LT(MaxAbs(LookAtRotation(d, 0.7 + 0.3) - ExpSO3(Eigen::Vector3d(0, 0, 0.3)) * r), 1e-14);
  }
}

}  // namespace
}  // namespace vision
