// Scoring 3D pose hypotheses against ground truth (Drost et al. 2010; Rudorfer & Kroischke).
//
// Definitions:
// - correct pose: translation error (at the model's surface centroid) < diameter / 10 and rotation
//   error < 12 degrees, both the minimum over the object's symmetry group.
// - reported hypotheses: ours, the ones it marks present (it is decisive); a non-decisive peer,
//   every hypothesis it returns, best first.
// - recognition rate: over (object, scene) cases showing the object, the fraction whose first
//   reported hypothesis is a correct pose of some instance. `lt84`: only cases whose least occluded
//   instance is under 84 % occluded (Mian's definition: 1 - visible / total surface area).
// - two-instance score (the seed's rule, scenes with two instances): 1 if the two first reported
//   hypotheses are correct poses of the two different instances, 0.5 if only the first is correct,
//   0 if the first is not.
// - false-positive rate: over cases without the object, the fraction with any reported hypothesis.
// - instance-count accuracy (decisive pipelines only): reported count == true count, all cases.
// - pose errors: means over correct reported hypotheses (first, and the second when it is the
//   other instance), translation in % of the diameter.
#ifndef RECOGNITION_BENCH_PPF_EVAL_H_
#define RECOGNITION_BENCH_PPF_EVAL_H_

#include <Eigen/Core>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "vision/shape/oriented_cloud.h"

namespace bench {

inline constexpr double kMaxRotationErrorDeg = 12;
inline constexpr double kMaxTranslationErrorDiameters = 0.1;
inline constexpr double kOcclusionCutoff = 0.84;

// Proper rotations S (object frame, about the origin) with object == S * object.
struct Symmetry {
  std::vector<Eigen::Matrix3d> rotations = {Eigen::Matrix3d::Identity()};  // identity first
  // A continuous symmetry about `axis` through the origin; `rotations` then holds the discrete
  // ones that keep the axis (identity, and the flip for a cylinder).
  bool continuous = false;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
};

// Rotations by 2 pi k / n about `axis`, k = 0..n-1.
std::vector<Eigen::Matrix3d> CyclicGroup(const Eigen::Vector3d& axis, int n);
// The identity and half turns about x, y and z (a box with three unequal sides).
std::vector<Eigen::Matrix3d> KleinGroup();

// Angle of the rotation truth^T * estimate, degrees, minimised over the symmetry group.
double RotationErrorDeg(const Eigen::Matrix3d& truth, const Eigen::Matrix3d& estimate,
                        const Symmetry& symmetry);

struct PoseError {
  double translation = INFINITY;  // metres, at the centroid
  double rotation_deg = INFINITY;
};

PoseError ComputePoseError(const vision::RigidPose& truth, const vision::RigidPose& estimate,
                           const Eigen::Vector3d& centroid, const Symmetry& symmetry);
bool IsCorrect(const PoseError& error, double diameter);

// Largest distance between two of `points` (exact up to 6000 points, else over an even subsample
// of 6000: well under 1 % short for the scanned models used here).
double PointSetDiameter(const std::vector<Eigen::Vector3d>& points);

struct TruthInstance {
  vision::RigidPose pose;  // camera (scene) from object
  double occlusion = 0;    // [0, 1]; NaN when unknown (then counted as < 84 %)
};

// One (object, scene) decision.
struct EvalCase {
  std::string set;
  std::string object;
  std::string scene;
  std::vector<TruthInstance> truth;  // empty: the object is absent
  double diameter = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Symmetry symmetry;
};

struct Hypothesis {
  vision::RigidPose pose;
  bool present = true;
  double score = NAN;
  double margin = NAN;  // a decisive pipeline's ShapeDetection::margin
  double close_occlusion = NAN;  // ours: ShapeDetection::close_occlusion
};

struct CaseScore {
  int instances = 0;
  bool recognised = false;          // first reported hypothesis correct
  bool first_any_correct = false;   // first hypothesis correct, present or not
  bool lt84 = false;                // counts towards recognition_rate_lt84
  double two_instance_score = NAN;  // scenes with two instances only
  int reported = 0;
  bool count_correct = false;  // reported == instances
  bool false_positive = false;
  std::vector<PoseError> correct_errors;
  // Errors of the first hypothesis against the nearest instance, for diagnosing near misses.
  PoseError first_error;
  // Every hypothesis returned (ours: the present ones, or else the best-scoring rejected one), in
  // order: its margin, whether it was reported present, and whether it lies on an instance of
  // the object (correct by Drost's rule against the nearest). How near a spurious fit came to
  // being reported, or a true one to being missed, says more than a false-positive rate over a
  // few dozen scenes.
  struct Decision {
    double margin = NAN;
    bool present = false;
    bool on_instance = false;
    double close_occlusion = NAN;  // ours only: what the margin's close-occlusion term weighs
  };
  std::vector<Decision> decisions;
};

// `hypotheses` best first. `decisive`: only present ones are reported.
CaseScore ScoreCase(const EvalCase& eval_case, const std::vector<Hypothesis>& hypotheses,
                    bool decisive);

// Sums of CaseScores, for one pipeline over one set or over everything.
struct PpfTally {
  int cases = 0;
  int present_cases = 0, recognised = 0, first_any_correct = 0;
  int one_instance_cases = 0, one_instance_recognised = 0;
  int lt84_cases = 0, lt84_recognised = 0;
  int two_instance_cases = 0;
  double two_instance_score_sum = 0;
  int absent_cases = 0, false_positives = 0;
  int count_correct = 0;
  int correct_poses = 0;
  double translation_pct_sum = 0, rotation_deg_sum = 0;
  double ms_sum = 0;
  int timed = 0;

  void Add(const CaseScore& score, double diameter, double ms);
  void Add(const PpfTally& other);

  double recognition_rate() const;
  double recognition_rate_lt84() const;
  double one_instance_rate() const;
  double two_instance_rate() const;
  double false_positive_rate() const;
  double instance_count_accuracy() const;
  double translation_error_pct() const;
  double rotation_error_deg() const;
  double ms_per_case() const;
};

}  // namespace bench

#endif  // RECOGNITION_BENCH_PPF_EVAL_H_
