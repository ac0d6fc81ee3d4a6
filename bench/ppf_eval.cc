#include "bench/ppf_eval.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace bench {
namespace {

double Ratio(double num, double den) {
  return den > 0 ? num / den : std::numeric_limits<double>::quiet_NaN();
}

double AngleDeg(const Eigen::Matrix3d& r) {
  const double c = std::clamp((r.trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / std::numbers::pi;
}

double VectorAngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  // atan2 of |a x b| and a . b: exact near 0 and 180 degrees, where acos is not.
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / std::numbers::pi;
}

// The truth instance the hypothesis is nearest to (by rotation, then translation), with its error.
int NearestInstance(const EvalCase& c, const vision::RigidPose& pose, PoseError* error) {
  int best = -1;
  for (size_t i = 0; i < c.truth.size(); ++i) {
    const PoseError e = ComputePoseError(c.truth[i].pose, pose, c.centroid, c.symmetry);
    const bool ok = IsCorrect(e, c.diameter);
    const bool best_ok = best >= 0 && IsCorrect(*error, c.diameter);
    if (best < 0 || (ok && !best_ok) ||
        (ok == best_ok &&
         e.translation / c.diameter + e.rotation_deg / kMaxRotationErrorDeg <
             error->translation / c.diameter + error->rotation_deg / kMaxRotationErrorDeg)) {
      best = static_cast<int>(i);
      *error = e;
    }
  }
  return best;
}

}  // namespace

std::vector<Eigen::Matrix3d> CyclicGroup(const Eigen::Vector3d& axis, int n) {
  std::vector<Eigen::Matrix3d> group;
  for (int k = 0; k < n; ++k) {
    group.push_back(
        Eigen::AngleAxisd(2 * std::numbers::pi * k / n, axis.normalized()).toRotationMatrix());
  }
  return group;
}

std::vector<Eigen::Matrix3d> KleinGroup() {
  std::vector<Eigen::Matrix3d> group = {Eigen::Matrix3d::Identity()};
  for (int axis = 0; axis < 3; ++axis) {
    Eigen::Matrix3d s = -Eigen::Matrix3d::Identity();
    s(axis, axis) = 1;
    group.push_back(s);
  }
  return group;
}

double RotationErrorDeg(const Eigen::Matrix3d& truth, const Eigen::Matrix3d& estimate,
                        const Symmetry& symmetry) {
  // estimate ~ truth * S for some symmetry S: the residual is S^T * truth^T * estimate.
  const Eigen::Matrix3d d = truth.transpose() * estimate;
  double best = INFINITY;
  for (const Eigen::Matrix3d& s : symmetry.rotations) {
    const Eigen::Matrix3d r = s.transpose() * d;
    // About a continuous axis, the best twist leaves only the swing: the angle by which r moves
    // the axis (swing-twist decomposition).
    best = std::min(
        best, symmetry.continuous ? VectorAngleDeg(symmetry.axis, r * symmetry.axis) : AngleDeg(r));
  }
  return best;
}

PoseError ComputePoseError(const vision::RigidPose& truth, const vision::RigidPose& estimate,
                           const Eigen::Vector3d& centroid, const Symmetry& symmetry) {
  const Eigen::Vector3d at_truth = truth.rotation * centroid + truth.translation;
  const Eigen::Vector3d at_estimate = estimate.rotation * centroid + estimate.translation;
  return {.translation = (at_truth - at_estimate).norm(),
          .rotation_deg = RotationErrorDeg(truth.rotation, estimate.rotation, symmetry)};
}

bool IsCorrect(const PoseError& error, double diameter) {
  return error.translation < kMaxTranslationErrorDiameters * diameter &&
         error.rotation_deg < kMaxRotationErrorDeg;
}

double PointSetDiameter(const std::vector<Eigen::Vector3d>& points) {
  constexpr size_t kMaxPoints = 6000;
  std::vector<Eigen::Vector3d> sample;
  const size_t step = (points.size() + kMaxPoints - 1) / kMaxPoints;
  for (size_t i = 0; i < points.size(); i += std::max<size_t>(step, 1)) sample.push_back(points[i]);
  double best = 0;
  for (size_t i = 0; i < sample.size(); ++i) {
    for (size_t j = i + 1; j < sample.size(); ++j) {
      best = std::max(best, (sample[i] - sample[j]).squaredNorm());
    }
  }
  return std::sqrt(best);
}

CaseScore ScoreCase(const EvalCase& c, const std::vector<Hypothesis>& hypotheses, bool decisive) {
  CaseScore s;
  s.instances = static_cast<int>(c.truth.size());
  std::vector<const Hypothesis*> reported;
  for (const Hypothesis& h : hypotheses) {
    if (!decisive || h.present) reported.push_back(&h);
  }
  s.reported = static_cast<int>(reported.size());
  s.count_correct = s.reported == s.instances;
  for (const Hypothesis& h : hypotheses) {
    bool on_instance = false;
    if (!c.truth.empty()) {
      PoseError e;
      NearestInstance(c, h.pose, &e);
      on_instance = IsCorrect(e, c.diameter);
    }
    s.decisions.push_back({h.margin, !decisive || h.present, on_instance, h.close_occlusion});
  }
  if (c.truth.empty()) {
    s.false_positive = !reported.empty();
    return s;
  }
  double least_occluded = INFINITY;
  for (const TruthInstance& t : c.truth) {
    least_occluded = std::min(least_occluded, std::isnan(t.occlusion) ? 0.0 : t.occlusion);
  }
  s.lt84 = least_occluded < kOcclusionCutoff;
  if (!hypotheses.empty()) {
    PoseError e;
    NearestInstance(c, hypotheses[0].pose, &e);
    s.first_error = e;
    s.first_any_correct = IsCorrect(e, c.diameter);
  }
  if (reported.empty()) {
    if (s.instances == 2) s.two_instance_score = 0;
    return s;
  }
  PoseError first;
  const int first_instance = NearestInstance(c, reported[0]->pose, &first);
  s.recognised = IsCorrect(first, c.diameter);
  if (s.recognised) s.correct_errors.push_back(first);
  if (s.instances == 2) {
    s.two_instance_score = 0;
    if (s.recognised) {
      s.two_instance_score = 0.5;
      if (reported.size() >= 2) {
        // The second must be the other instance: a second pose of the same one (a symmetric
        // duplicate) or clutter only keeps the 50 %.
        EvalCase other = c;
        other.truth = {c.truth[1 - first_instance]};
        PoseError second;
        NearestInstance(other, reported[1]->pose, &second);
        if (IsCorrect(second, c.diameter)) {
          s.two_instance_score = 1;
          s.correct_errors.push_back(second);
        }
      }
    }
  }
  return s;
}

void PpfTally::Add(const CaseScore& s, double diameter, double ms) {
  ++cases;
  count_correct += s.count_correct ? 1 : 0;
  if (std::isfinite(ms)) {
    ms_sum += ms;
    ++timed;
  }
  if (s.instances == 0) {
    ++absent_cases;
    false_positives += s.false_positive ? 1 : 0;
    return;
  }
  ++present_cases;
  recognised += s.recognised ? 1 : 0;
  first_any_correct += s.first_any_correct ? 1 : 0;
  if (s.instances == 1) {
    ++one_instance_cases;
    one_instance_recognised += s.recognised ? 1 : 0;
  }
  if (s.lt84) {
    ++lt84_cases;
    lt84_recognised += s.recognised ? 1 : 0;
  }
  if (s.instances == 2) {
    ++two_instance_cases;
    two_instance_score_sum += s.two_instance_score;
  }
  for (const PoseError& e : s.correct_errors) {
    ++correct_poses;
    translation_pct_sum += 100 * e.translation / diameter;
    rotation_deg_sum += e.rotation_deg;
  }
}

void PpfTally::Add(const PpfTally& o) {
  cases += o.cases;
  present_cases += o.present_cases;
  recognised += o.recognised;
  first_any_correct += o.first_any_correct;
  one_instance_cases += o.one_instance_cases;
  one_instance_recognised += o.one_instance_recognised;
  lt84_cases += o.lt84_cases;
  lt84_recognised += o.lt84_recognised;
  two_instance_cases += o.two_instance_cases;
  two_instance_score_sum += o.two_instance_score_sum;
  absent_cases += o.absent_cases;
  false_positives += o.false_positives;
  count_correct += o.count_correct;
  correct_poses += o.correct_poses;
  translation_pct_sum += o.translation_pct_sum;
  rotation_deg_sum += o.rotation_deg_sum;
  ms_sum += o.ms_sum;
  timed += o.timed;
}

double PpfTally::recognition_rate() const { return Ratio(recognised, present_cases); }
double PpfTally::recognition_rate_lt84() const { return Ratio(lt84_recognised, lt84_cases); }
double PpfTally::one_instance_rate() const {
  return Ratio(one_instance_recognised, one_instance_cases);
}
double PpfTally::two_instance_rate() const {
  return Ratio(two_instance_score_sum, two_instance_cases);
}
double PpfTally::false_positive_rate() const { return Ratio(false_positives, absent_cases); }
double PpfTally::instance_count_accuracy() const { return Ratio(count_correct, cases); }
double PpfTally::translation_error_pct() const { return Ratio(translation_pct_sum, correct_poses); }
double PpfTally::rotation_error_deg() const { return Ratio(rotation_deg_sum, correct_poses); }
double PpfTally::ms_per_case() const { return Ratio(ms_sum, timed); }

}  // namespace bench
