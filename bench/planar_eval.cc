#include "bench/planar_eval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace bench {
namespace {

double Ratio(double num, double den) {
  return den > 0 ? num / den : std::numeric_limits<double>::quiet_NaN();
}

cv::Point2d Map(const cv::Matx33d& h, double x, double y) {
  const cv::Vec3d q = h * cv::Vec3d(x, y, 1);
  return {q[0] / q[2], q[1] / q[2]};
}

}  // namespace

void Tally::Add(const Tally& o) {
  scenes += o.scenes;
  objects += o.objects;
  recognised += o.recognised;
  wrong_pose += o.wrong_pose;
  corner_error_sum += o.corner_error_sum;
  absent_decisions += o.absent_decisions;
  false_positives += o.false_positives;
  scenes_with_absent += o.scenes_with_absent;
  scenes_with_false_positive += o.scenes_with_false_positive;
  extra_instances += o.extra_instances;
  ms_sum += o.ms_sum;
  cpu_ms_sum += o.cpu_ms_sum;
  stage_sum.features_ms += o.stage_sum.features_ms;
  stage_sum.match_ms += o.stage_sum.match_ms;
  stage_sum.verify_ms += o.stage_sum.verify_ms;
}

double Tally::recognition_rate() const { return Ratio(recognised, objects); }
double Tally::false_positive_rate() const {
  return Ratio(false_positives, static_cast<double>(absent_decisions));
}
double Tally::scene_false_positive_rate() const {
  return Ratio(scenes_with_false_positive, scenes_with_absent);
}
double Tally::mean_corner_error_px() const { return Ratio(corner_error_sum, recognised); }
double Tally::ms_per_image() const { return Ratio(ms_sum, scenes); }
double Tally::cpu_ms_per_image() const { return Ratio(cpu_ms_sum, scenes); }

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

Tally ScoreScene(const Scene& scene, const Recognition& recognition, double ms, double cpu_ms,
                 const std::vector<cv::Size>& catalogue, double threshold_px) {
  Tally t;
  t.scenes = 1;
  t.ms_sum = ms;
  t.cpu_ms_sum = cpu_ms;
  t.stage_sum = recognition.stages;
  std::set<int> shown;
  for (const PlacedObject& object : scene.objects) {
    shown.insert(object.model);
    ++t.objects;
    double best = std::numeric_limits<double>::infinity();
    int instances = 0;
    for (const Detection& d : recognition.present) {
      if (d.model != object.model) continue;
      ++instances;
      best = std::min(best, MeanCornerError(d.homography, object.homography,
                                            catalogue.at(object.model)));
    }
    if (instances == 0) continue;
    t.extra_instances += instances - 1;
    if (best < threshold_px) {
      ++t.recognised;
      t.corner_error_sum += best;
    } else {
      ++t.wrong_pose;
    }
  }
  std::set<int> reported_absent;
  for (const Detection& d : recognition.present) {
    if (!shown.contains(d.model)) reported_absent.insert(d.model);
  }
  t.absent_decisions = static_cast<long>(catalogue.size() - shown.size());
  t.false_positives = static_cast<int>(reported_absent.size());
  if (t.absent_decisions > 0) {
    t.scenes_with_absent = 1;
    t.scenes_with_false_positive = reported_absent.empty() ? 0 : 1;
  }
  return t;
}

}  // namespace bench
