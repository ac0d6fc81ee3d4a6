#include "vision/calibration/hand_eye.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <utility>

#include <Eigen/Dense>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace vision {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A motion between stations i and j: A X = X B with A the gripper's (or, eye-to-hand, the base's
// seen from the gripper) and B the camera's, with their rotation vectors (taken once: every check
// and solver needs them).
struct Motion {
  SE3 a, b;
  int i = 0, j = 0;
  Eigen::Vector3d log_a, log_b;
};

bool IsRigidMotion(const SE3& t) {
  const Eigen::Matrix3d& r = t.rotation();
  return r.allFinite() && t.translation().allFinite() &&
         (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-6 &&
         std::abs(r.determinant() - 1.0) <= 1e-6;
}

// The fixed frame's view of the gripper per station: eye-in-hand the robot pose itself; eye-to-hand
// its inverse, which turns the eye-to-hand chain into the eye-in-hand one (X = base_from_camera).
SE3 Hand(const HandEyeStation& s, HandEyeSetup setup) {
  return setup == HandEyeSetup::kEyeInHand ? s.base_from_gripper : s.base_from_gripper.Inverse();
}

// Eye-in-hand: the target is fixed, so G_i X C_i = G_j X C_j, i.e. (G_j^-1 G_i) X = X (C_j C_i^-1).
std::vector<Motion> MotionsOf(std::span<const HandEyeStation> stations, HandEyeSetup setup) {
  std::vector<Motion> motions;
  motions.reserve(stations.size() * (stations.size() - 1) / 2);
  for (size_t i = 0; i < stations.size(); ++i) {
    for (size_t j = i + 1; j < stations.size(); ++j) {
      Motion m{Hand(stations[j], setup).Inverse() * Hand(stations[i], setup),
               stations[j].camera_from_target * stations[i].camera_from_target.Inverse(),
               static_cast<int>(i), static_cast<int>(j)};
      m.log_a = LogSO3(m.a.rotation());
      m.log_b = LogSO3(m.b.rotation());
      motions.push_back(std::move(m));
    }
  }
  return motions;
}

// Similar rotations turn by the same angle: a pair that does not is not A X = X B at all.
absl::Status CheckAngles(const std::vector<Motion>& motions, int stations, double max_mismatch) {
  std::vector<int> mismatches(stations, 0);
  const Motion* first = nullptr;
  double first_a = 0, first_b = 0;
  int count = 0;
  for (const Motion& m : motions) {
    const double a = m.log_a.norm() / kDeg, b = m.log_b.norm() / kDeg;
    if (std::abs(a - b) <= max_mismatch) continue;
    if (first == nullptr) first = &m, first_a = a, first_b = b;
    ++count, ++mismatches[m.i], ++mismatches[m.j];
  }
  if (first == nullptr) return absl::OkStatus();
  const int worst = static_cast<int>(std::max_element(mismatches.begin(), mismatches.end()) -
                                     mismatches.begin());
  return absl::InvalidArgumentError(absl::StrFormat(
      "inconsistent stations: between stations %d and %d the gripper turns by %.2f deg but the "
      "camera by %.2f deg (%d of %d pairs differ by over %.1f deg; station %d is in %d of them). "
      "Robot poses must be base_from_gripper and target poses camera_from_target, paired in order",
      first->i, first->j, first_a, first_b, count, static_cast<int>(motions.size()), max_mismatch,
      worst, mismatches[worst]));
}

// The second singular value over the first of the stacked unit rotation axes: ~ the sine of their
// spread about the principal axis (0 when all are parallel).
double AxisSpreadDeg(const std::vector<Motion>& motions) {
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Motion& m : motions) {
    const Eigen::Vector3d axis = m.log_a.normalized();
    scatter += axis * axis.transpose();
  }
  const Eigen::Vector3d eigen =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
  return std::asin(std::min(1.0, std::sqrt(std::max(0.0, eigen(1)) / eigen(2)))) / kDeg;
}

// Least squares over many rows in bounded memory: rows are gathered in blocks, and each full block
// is folded into the upper-triangular factor R of everything so far by one more QR (of R stacked
// on the block), which is as stable as one QR of all the rows. 1000 stations are 499,500 motions:
// their stacked systems would take hundreds of MB.
class StreamingQr {
 public:
  explicit StreamingQr(int cols) : stack_(kBlockRows + cols, cols) {}

  // Appends `rows` (at most kBlockRows of them, `cols` wide).
  void Add(const Eigen::Ref<const Eigen::MatrixXd>& rows) {
    if (used_ + rows.rows() > stack_.rows()) Fold();
    stack_.middleRows(used_, rows.rows()) = rows;
    used_ += rows.rows();
  }

  // R (cols x cols, upper triangular) with R^T R = A^T A for the rows added.
  Eigen::MatrixXd Factor() {
    Fold();
    Eigen::MatrixXd r = Eigen::MatrixXd::Zero(stack_.cols(), stack_.cols());
    r.topRows(used_) = stack_.topRows(used_).triangularView<Eigen::Upper>();
    return r;
  }

 private:
  static constexpr Eigen::Index kBlockRows = 4096;

  void Fold() {
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(stack_.topRows(used_));
    used_ = std::min(used_, stack_.cols());
    stack_.topRows(used_) = qr.matrixQR().topRows(used_).triangularView<Eigen::Upper>();
  }

  Eigen::MatrixXd stack_;
  Eigen::Index used_ = 0;
};

// The least-squares x of A x = b from the factor of the augmented rows [A b] (3 unknowns).
Eigen::Vector3d SolveAugmented(StreamingQr& rows) {
  const Eigen::MatrixXd r = rows.Factor();
  return r.topLeftCorner<3, 3>().triangularView<Eigen::Upper>().solve(r.block<3, 1>(0, 3));
}

// Tsai and Lenz: with P = 2 sin(theta / 2) axis, skew(P_A + P_B) P' = P_B - P_A for
// P' = tan(theta_X / 2) axis_X (the Cayley form of R_A = R_X R_B R_X^T), least squares over all
// motions.
Eigen::Matrix3d TsaiRotation(const std::vector<Motion>& motions) {
  auto modified_rodrigues = [](const Eigen::Vector3d& phi) -> Eigen::Vector3d {
    const double theta = phi.norm();
    return 2.0 * std::sin(theta / 2.0) / theta * phi;
  };
  StreamingQr rows(4);
  for (const Motion& m : motions) {
    const Eigen::Vector3d pa = modified_rodrigues(m.log_a);
    const Eigen::Vector3d pb = modified_rodrigues(m.log_b);
    Eigen::Matrix<double, 3, 4> row;
    row << Hat(pa + pb), pb - pa;
    rows.Add(row);
  }
  const Eigen::Vector3d p_prime = SolveAugmented(rows);
  const double norm = p_prime.norm();
  if (norm == 0) return Eigen::Matrix3d::Identity();
  return ExpSO3(2.0 * std::atan(norm) / norm * p_prime);
}

// Park and Martin: log(R_A) = R_X log(R_B); R_X by orthogonal Procrustes over all motions (their
// (M^T M)^-1/2 M^T, with the determinant kept at +1).
Eigen::Matrix3d ParkRotation(const std::vector<Motion>& motions) {
  Eigen::Matrix3d correlation = Eigen::Matrix3d::Zero();
  for (const Motion& m : motions) {
    correlation += m.log_a * m.log_b.transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(correlation, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// Given R_X: (R_A - I) t_X = R_X t_B - t_A, least squares.
Eigen::Vector3d Translation(const std::vector<Motion>& motions, const Eigen::Matrix3d& rx) {
  StreamingQr rows(4);
  for (const Motion& m : motions) {
    Eigen::Matrix<double, 3, 4> row;
    row << m.a.rotation() - Eigen::Matrix3d::Identity(),
        rx * m.b.translation() - m.a.translation();
    rows.Add(row);
  }
  return SolveAugmented(rows);
}

// Daniilidis: the dual quaternions of A and B (scalar parts made equal, as similar motions have
// them) give 6 linear equations each in X's dual quaternion (q, q'); X is the combination of the
// two smallest right singular vectors with |q| = 1 and q . q' = 0.
SE3 Daniilidis(const std::vector<Motion>& motions) {
  StreamingQr rows(8);
  for (size_t k = 0; k < motions.size(); ++k) {
    Eigen::Matrix<double, 6, 8> system = Eigen::Matrix<double, 6, 8>::Zero();
    Eigen::Quaterniond qa(motions[k].a.rotation()), qb(motions[k].b.rotation());
    // q and -q are one rotation; similar rotations have equal scalar parts, cos(theta / 2), so
    // both are taken >= 0.
    if (qa.w() < 0) qa.coeffs() *= -1;
    if (qb.w() < 0) qb.coeffs() *= -1;
    const Eigen::Vector3d ta = motions[k].a.translation(), tb = motions[k].b.translation();
    // The dual parts: q' = (0, t) q / 2.
    auto dual = [](const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
      return Eigen::Quaterniond(0.5 * (Eigen::Quaterniond(0, t.x(), t.y(), t.z()) * q).coeffs());
    };
    const Eigen::Quaterniond da = dual(ta, qa), db = dual(tb, qb);
    auto block = [&](int row, int col, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
      system.block<3, 1>(row, col) = a - b;
      system.block<3, 3>(row, col + 1) = Hat(a + b);
    };
    block(0, 0, qa.vec(), qb.vec());
    block(3, 0, da.vec(), db.vec());
    block(3, 4, qa.vec(), qb.vec());
    rows.Add(system);
  }
  // The null space of the tall system is that of its 8 x 8 triangular factor.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(rows.Factor(), Eigen::ComputeFullV);
  const Eigen::Matrix<double, 8, 1> v1 = svd.matrixV().col(6), v2 = svd.matrixV().col(7);
  const Eigen::Vector4d u1 = v1.head<4>(), w1 = v1.tail<4>(), u2 = v2.head<4>(), w2 = v2.tail<4>();
  // q . q' = 0: s^2 u1.w1 + s (u1.w2 + u2.w1) + u2.w2 = 0 with s = l1 / l2.
  const double qa = u1.dot(w1), qb = u1.dot(w2) + u2.dot(w1), qc = u2.dot(w2);
  std::vector<double> roots;
  if (std::abs(qa) < 1e-12) {
    roots.push_back(-qc / qb);
  } else {
    const double disc = std::sqrt(std::max(0.0, qb * qb - 4 * qa * qc));
    roots = {(-qb + disc) / (2 * qa), (-qb - disc) / (2 * qa)};
  }
  // |q| = 1: the root with the larger |s u1 + u2| sets the scale.
  double best_s = roots[0], best_norm = -1;
  for (double s : roots) {
    const double norm = s * s * u1.dot(u1) + 2 * s * u1.dot(u2) + u2.dot(u2);
    if (norm > best_norm) best_s = s, best_norm = norm;
  }
  const double l2 = 1.0 / std::sqrt(best_norm), l1 = best_s * l2;
  const Eigen::Vector4d q = l1 * u1 + l2 * u2, dq = l1 * w1 + l2 * w2;
  const Eigen::Quaterniond rotation(q(0), q(1), q(2), q(3));
  const Eigen::Quaterniond dual(dq(0), dq(1), dq(2), dq(3));
  const Eigen::Vector3d t = 2.0 * (dual * rotation.conjugate()).vec();
  return SE3(NearestRotation(rotation.normalized().toRotationMatrix()), t);
}

// Each station's target pose in the fixed frame, G_i X C_i, against their mean.
void FillResiduals(std::span<const HandEyeStation> stations, HandEyeSetup setup,
                   HandEyeResult* result) {
  std::vector<SE3> targets;
  Eigen::Matrix3d rotation_sum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d translation_sum = Eigen::Vector3d::Zero();
  for (const HandEyeStation& s : stations) {
    targets.push_back(Hand(s, setup) * result->transform * s.camera_from_target);
    rotation_sum += targets.back().rotation();
    translation_sum += targets.back().translation();
  }
  result->target = SE3(NearestRotation(rotation_sum),
                       translation_sum / static_cast<double>(stations.size()));
  for (const SE3& t : targets) {
    HandEyeStationResidual r;
    r.rotation_deg = RotationDistanceDeg(t.rotation(), result->target.rotation());
    r.translation_m = (t.translation() - result->target.translation()).norm();
    result->residual_rotation_deg += r.rotation_deg / static_cast<double>(stations.size());
    result->residual_translation_m += r.translation_m / static_cast<double>(stations.size());
    result->residuals.push_back(r);
  }
}

}  // namespace

absl::StatusOr<HandEyeResult> CalibrateHandEye(std::span<const HandEyeStation> stations,
                                               const HandEyeOptions& options) {
  if (stations.size() < 3) {
    return absl::InvalidArgumentError(absl::StrCat(
        "hand-eye calibration needs at least 3 stations (two motions with different rotation "
        "axes), got ", stations.size()));
  }
  for (size_t i = 0; i < stations.size(); ++i) {
    const HandEyeStation& s = stations[i];
    if (!IsRigidMotion(s.base_from_gripper)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "station ", i, ": base_from_gripper is not a finite rigid motion (its rotation must be "
          "orthonormal with determinant 1)"));
    }
    if (!IsRigidMotion(s.camera_from_target)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "station ", i, ": camera_from_target is not a finite rigid motion (its rotation must be "
          "orthonormal with determinant 1)"));
    }
  }
  std::vector<Motion> motions = MotionsOf(stations, options.setup);
  if (absl::Status s = CheckAngles(motions, static_cast<int>(stations.size()),
                                   options.max_angle_mismatch_deg);
      !s.ok()) {
    return s;
  }
  std::erase_if(motions, [&](const Motion& m) {
    return m.log_a.norm() / kDeg < options.min_motion_rotation_deg;
  });
  if (motions.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "degenerate motion: the gripper turns by less than %.1f deg between every two stations; "
        "rotate it between stations (tens of degrees about different axes)",
        options.min_motion_rotation_deg));
  }
  if (const double spread = AxisSpreadDeg(motions); spread < options.min_axis_spread_deg) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "degenerate motion: the rotation axes between stations are parallel (spread %.2f deg, "
        "under %.1f deg), so the rotation about them is unobservable; rotate the gripper about "
        "at least two different axes",
        spread, options.min_axis_spread_deg));
  }

  HandEyeResult result;
  result.motions_used = static_cast<int>(motions.size());
  switch (options.method) {
    case HandEyeMethod::kTsaiLenz: {
      const Eigen::Matrix3d r = TsaiRotation(motions);
      result.transform = SE3(r, Translation(motions, r));
      break;
    }
    case HandEyeMethod::kParkMartin: {
      const Eigen::Matrix3d r = ParkRotation(motions);
      result.transform = SE3(r, Translation(motions, r));
      break;
    }
    case HandEyeMethod::kDaniilidis:
      result.transform = Daniilidis(motions);
      break;
  }
  FillResiduals(stations, options.setup, &result);
  return result;
}

std::string HandEyeMethodName(HandEyeMethod method) {
  switch (method) {
    case HandEyeMethod::kTsaiLenz: return "tsai";
    case HandEyeMethod::kParkMartin: return "park";
    case HandEyeMethod::kDaniilidis: return "daniilidis";
  }
  return "unknown";
}

}  // namespace vision
