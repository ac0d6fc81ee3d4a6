#include "bench/planar_eval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include <opencv2/imgproc.hpp>

namespace bench {
namespace {

double Ratio(double num, double den) {
  return den > 0 ? num / den : std::numeric_limits<double>::quiet_NaN();
}

cv::Point2d Map(const cv::Matx33d& h, double x, double y) {
  const cv::Vec3d q = h * cv::Vec3d(x, y, 1);
  return {q[0] / q[2], q[1] / q[2]};
}

// The value under `split`, 0 if none.
template <typename T>
T OfSplit(const std::map<std::string, T>& by_split, std::string_view split) {
  const auto it = by_split.find(std::string(split));
  return it == by_split.end() ? T{} : it->second;
}

}  // namespace

void ScoreCalibration::Add(double score, bool right) {
  if (!std::isfinite(score)) return;
  const int b = std::clamp(static_cast<int>(score * kBins), 0, kBins - 1);
  ++count[b];
  correct[b] += right ? 1 : 0;
  score_sum[b] += score;
}

void ScoreCalibration::Add(const ScoreCalibration& o) {
  for (int b = 0; b < kBins; ++b) {
    count[b] += o.count[b];
    correct[b] += o.correct[b];
    score_sum[b] += o.score_sum[b];
  }
}

int ScoreCalibration::total() const {
  int n = 0;
  for (int c : count) n += c;
  return n;
}

double ScoreCalibration::precision(int b) const { return Ratio(correct[b], count[b]); }

double ScoreCalibration::expected_calibration_error() const {
  const int n = total();
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  double ece = 0;
  for (int b = 0; b < kBins; ++b) {
    if (count[b] > 0) ece += count[b] * std::abs(precision(b) - score_sum[b] / count[b]) / n;
  }
  return ece;
}

void Tally::Add(const Tally& o) {
  scenes += o.scenes;
  objects += o.objects;
  recognised += o.recognised;
  wrong_pose += o.wrong_pose;
  corner_error_sum += o.corner_error_sum;
  reporting_inliers += o.reporting_inliers;
  doubled_octave_inliers += o.doubled_octave_inliers;
  corner_errors.insert(corner_errors.end(), o.corner_errors.begin(), o.corner_errors.end());
  absent_decisions += o.absent_decisions;
  false_positives += o.false_positives;
  plausible_false_positives += o.plausible_false_positives;
  scenes_with_absent += o.scenes_with_absent;
  scenes_with_false_positive += o.scenes_with_false_positive;
  extra_instances += o.extra_instances;
  ms_sum += o.ms_sum;
  cpu_ms_sum += o.cpu_ms_sum;
  stage_sum.features_ms += o.stage_sum.features_ms;
  stage_sum.match_ms += o.stage_sum.match_ms;
  stage_sum.verify_ms += o.stage_sum.verify_ms;
  for (const auto& [name, n] : o.misses_by_model) misses_by_model[name] += n;
  for (const auto& [name, n] : o.false_positives_by_model) false_positives_by_model[name] += n;
  for (const auto& [split, n] : o.objects_by_split) objects_by_split[split] += n;
  for (const auto& [split, n] : o.recognised_by_split) recognised_by_split[split] += n;
  for (const auto& [split, e] : o.corner_error_sum_by_split) corner_error_sum_by_split[split] += e;
  calibration.Add(o.calibration);
}

double Tally::recognition_rate() const { return Ratio(recognised, objects); }
double Tally::recognition_rate(std::string_view split) const {
  return Ratio(OfSplit(recognised_by_split, split), OfSplit(objects_by_split, split));
}
double Tally::false_positive_rate() const {
  return Ratio(false_positives, static_cast<double>(absent_decisions));
}
double Tally::plausible_false_positive_rate() const {
  return Ratio(plausible_false_positives, static_cast<double>(absent_decisions));
}
double Tally::scene_false_positive_rate() const {
  return Ratio(scenes_with_false_positive, scenes_with_absent);
}
double Tally::mean_corner_error_px() const { return Ratio(corner_error_sum, recognised); }
double Tally::mean_corner_error_px(std::string_view split) const {
  return Ratio(OfSplit(corner_error_sum_by_split, split), OfSplit(recognised_by_split, split));
}
double Tally::doubled_octave_inlier_share() const {
  return Ratio(static_cast<double>(doubled_octave_inliers), static_cast<double>(reporting_inliers));
}
double Tally::ms_per_image() const { return Ratio(ms_sum, scenes); }
double Tally::cpu_ms_per_image() const { return Ratio(cpu_ms_sum, scenes); }

bool PlausibleOutline(const cv::Matx33d& h, cv::Size model) {
  const double w = model.width - 1;
  const double ht = model.height - 1;
  std::vector<cv::Point2f> outline;
  for (const cv::Point2d& c :
       {cv::Point2d(0, 0), cv::Point2d(w, 0), cv::Point2d(w, ht), cv::Point2d(0, ht)}) {
    const cv::Vec3d q = h * cv::Vec3d(c.x, c.y, 1);
    // A corner behind the camera (w <= 0) or at infinity is no outline.
    if (!(q[2] > 0) || !std::isfinite(q[0] / q[2]) || !std::isfinite(q[1] / q[2])) return false;
    outline.emplace_back(static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2]));
  }
  return cv::isContourConvex(outline) && cv::contourArea(outline) >= kMinOutlineArea;
}

double MeanCornerError(const cv::Matx33d& estimate, const cv::Matx33d& truth, cv::Size model) {
  const double w = model.width - 1;
  const double h = model.height - 1;
  const cv::Point2d corners[] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  double sum = 0;
  for (const cv::Point2d& c : corners) {
    const double d = cv::norm(Map(estimate, c.x, c.y) - Map(truth, c.x, c.y));
    // A degenerate estimate can put a corner at infinity; that is simply a wrong pose.
    sum += std::isfinite(d) ? d : std::numeric_limits<double>::infinity();
  }
  return sum / 4;
}

CommonCornerError CornerErrorOverCommonObjects(const Tally& t, const Tally& other) {
  CommonCornerError common;
  if (t.corner_errors.size() != other.corner_errors.size()) return common;
  double sum = 0, other_sum = 0;
  for (size_t i = 0; i < t.corner_errors.size(); ++i) {
    if (std::isnan(t.corner_errors[i]) || std::isnan(other.corner_errors[i])) continue;
    sum += t.corner_errors[i];
    other_sum += other.corner_errors[i];
    ++common.objects;
  }
  if (common.objects > 0) {
    common.error_px = sum / common.objects;
    common.other_error_px = other_sum / common.objects;
  }
  return common;
}

Tally ScoreScene(const Suite& suite, const Scene& scene, const Recognition& recognition, double ms,
                 double cpu_ms) {
  Tally t;
  t.scenes = 1;
  t.ms_sum = ms;
  t.cpu_ms_sum = cpu_ms;
  t.stage_sum = recognition.stages;
  std::set<int> shown;
  for (const PlacedObject& object : scene.objects) {
    shown.insert(object.model);
    ++t.objects;
    const std::string split(suite.models.at(object.model).split);
    ++t.objects_by_split[split];
    double best = std::numeric_limits<double>::infinity();
    const Detection* best_detection = nullptr;
    int instances = 0;
    for (const Detection& d : recognition.present) {
      if (d.model != object.model) continue;
      ++instances;
      const double error = MeanCornerError(d.homography, object.homography,
                                           suite.models.at(object.model).gray.size());
      if (error < best) best = error, best_detection = &d;
    }
    if (instances > 0) t.extra_instances += instances - 1;
    if (best < suite.threshold_px) {
      ++t.recognised;
      ++t.recognised_by_split[split];
      t.corner_error_sum += best;
      t.corner_error_sum_by_split[split] += best;
      t.corner_errors.push_back(best);
      if (best_detection->doubled_octave_inliers >= 0) {
        t.reporting_inliers += best_detection->inliers;
        t.doubled_octave_inliers += best_detection->doubled_octave_inliers;
      }
      continue;
    }
    t.corner_errors.push_back(NAN);
    if (instances > 0) ++t.wrong_pose;
    ++t.misses_by_model[suite.models[object.model].name];
  }
  // A hypothesis is right when it places a shown object within the threshold.
  auto right = [&](const Detection& d) {
    for (const PlacedObject& object : scene.objects) {
      if (object.model == d.model &&
          MeanCornerError(d.homography, object.homography,
                          suite.models.at(d.model).gray.size()) < suite.threshold_px) {
        return true;
      }
    }
    return false;
  };
  for (const Detection& d : recognition.present) t.calibration.Add(d.score, right(d));
  for (const Detection& d : recognition.rejected) t.calibration.Add(d.score, right(d));
  std::set<int> reported_absent, plausible_absent;
  for (const Detection& d : recognition.present) {
    if (shown.contains(d.model)) continue;
    reported_absent.insert(d.model);
    if (PlausibleOutline(d.homography, suite.models.at(d.model).gray.size())) {
      plausible_absent.insert(d.model);
    }
  }
  for (int m : reported_absent) ++t.false_positives_by_model[suite.models.at(m).name];
  t.absent_decisions = static_cast<long>(suite.models.size() - shown.size());
  t.false_positives = static_cast<int>(reported_absent.size());
  t.plausible_false_positives = static_cast<int>(plausible_absent.size());
  if (t.absent_decisions > 0) {
    t.scenes_with_absent = 1;
    t.scenes_with_false_positive = reported_absent.empty() ? 0 : 1;
  }
  return t;
}

}  // namespace bench
