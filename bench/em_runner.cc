#include "bench/em_runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"
#include "bench/json_writer.h"
#include "bench/views_scenes.h"
#include "vision/views/em_learning.h"
#include "vision/views/point_features.h"
#include "vision/views/views_matcher.h"

namespace bench {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kObjectSide = 0.2;      // metres
constexpr double kFoundFraction = 0.05;  // of the size: a learned feature matches a true one
constexpr double kDetectorRadiusPx = 3;
constexpr int kObjects = 5;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

absl::StatusOr<std::vector<Eigen::Vector2d>> Detect(const ViewsScene& s) {
  return vision::DetectPointFeatures(s.image);
}

absl::StatusOr<std::vector<vision::PosedPoints>> Posed(const std::vector<ViewsScene>& scenes,
                                                       const vision::PinholeCamera& camera,
                                                       bool detected) {
  std::vector<vision::PosedPoints> out;
  for (const ViewsScene& s : scenes) {
    vision::PosedPoints p{s.camera_from_object, camera, s.points};
    if (detected) {
      absl::StatusOr<std::vector<Eigen::Vector2d>> d = Detect(s);
      if (!d.ok()) return d.status();
      p.points = *std::move(d);
    }
    out.push_back(std::move(p));
  }
  return out;
}

// Adds one learned model's errors against `truth` to `f` (means accumulate; finished by caller).
void Score(const ViewsObject& truth, const vision::ViewsModel& model, FeatureFigures& f) {
  ++f.objects;
  f.true_features += static_cast<int>(truth.points.size());
  f.learned_features += static_cast<int>(model.features.size());
  for (const Eigen::Vector3d& p : truth.points) {
    double best = std::numeric_limits<double>::infinity();
    for (const vision::ViewsFeature& l : model.features) best = std::min(best, (l.mean - p).norm());
    if (best > kFoundFraction * truth.size) continue;
    ++f.found;
    const double pct = 100 * best / truth.size;
    f.error_pct_size += pct;
    f.error_pct_size_max = std::max(f.error_pct_size_max, pct);
  }
}

absl::StatusOr<FeatureFigures> LearnFigures(int views, int objects, uint64_t seed, bool detected,
                                            std::ostream& progress) {
  ViewsSceneOptions o;
  o.render = detected;
  const vision::PinholeCamera camera = ViewsCamera(o);
  FeatureFigures f;
  f.views = views;
  for (int i = 0; i < objects; ++i) {
    const ViewsObject object = RandomViewsObject(15, kObjectSide, seed * 100 + i);
    const std::vector<ViewsScene> scenes = RenderViews(&object, views, o, seed * 100 + i + 50);
    absl::StatusOr<std::vector<vision::PosedPoints>> posed = Posed(scenes, camera, detected);
    if (!posed.ok()) return posed.status();
    const Clock::time_point start = Clock::now();
    absl::StatusOr<vision::ViewsModel> model = vision::LearnViewsModel(*posed);
    f.learn_s += Seconds(start);
    if (!model.ok()) {
      ++f.objects;  // counted, nothing found
      f.true_features += 15;
      progress << "  learning failed: " << model.status() << "\n";
      continue;
    }
    Score(object, *model, f);
  }
  if (f.found > 0) f.error_pct_size /= f.found;
  if (f.objects > 0) f.learn_s /= f.objects;
  return f;
}

struct Trial {
  int truth = -1;  // object index, -1: absent
  std::vector<vision::ViewsDetection> detections;
  vision::SE3 pose;
  double ms = 0, detect_ms = 0;
};

// 5 objects learned from rendered views, then test images of each and of background only, every
// model's raw score kept (the threshold is applied afterwards).
absl::StatusOr<std::pair<std::vector<Trial>, std::vector<double>>> Classify(
    uint64_t seed, int images_per_object, std::ostream& progress) {
  ViewsSceneOptions o;
  const vision::PinholeCamera camera = ViewsCamera(o);
  std::vector<ViewsObject> objects;
  std::vector<vision::ViewsModel> models;
  for (int i = 0; i < kObjects; ++i) {
    const uint64_t s = seed * 1000 + i;
    objects.push_back(RandomViewsObject(15 + static_cast<int>(s % 16), kObjectSide, s));
    absl::StatusOr<std::vector<vision::PosedPoints>> posed =
        Posed(RenderViews(&objects.back(), 40, o, s + 500), camera, true);
    if (!posed.ok()) return posed.status();
    absl::StatusOr<vision::ViewsModel> model = vision::LearnViewsModel(*posed);
    if (!model.ok()) return model.status();
    models.push_back(*std::move(model));
  }
  std::vector<const vision::ViewsModel*> pointers;
  for (const vision::ViewsModel& m : models) pointers.push_back(&m);
  vision::ViewsMatchOptions match;
  match.decision_threshold = -std::numeric_limits<double>::max();
  std::vector<Trial> trials;
  for (int i = -1; i < kObjects; ++i) {
    const std::vector<ViewsScene> scenes = RenderViews(
        i < 0 ? nullptr : &objects[i], images_per_object, o, seed * 1000 + 900 + (i + 1) * 7);
    for (const ViewsScene& s : scenes) {
      Trial t;
      t.truth = i;
      t.pose = s.camera_from_object;
      const Clock::time_point detect = Clock::now();
      absl::StatusOr<std::vector<Eigen::Vector2d>> points = Detect(s);
      if (!points.ok()) return points.status();
      t.detect_ms = 1000 * Seconds(detect);
      const Clock::time_point start = Clock::now();
      absl::StatusOr<vision::ViewsClassification> c =
          vision::ClassifyViews(pointers, camera, *points, match);
      if (!c.ok()) return c.status();
      t.ms = 1000 * Seconds(start);
      t.detections = c->detections;
      trials.push_back(std::move(t));
    }
    progress << "  seed " << seed << ": " << (i < 0 ? "absent" : "object ")
             << (i < 0 ? "" : std::to_string(i)) << " images done\n";
  }
  std::vector<double> sizes;
  for (const ViewsObject& obj : objects) sizes.push_back(obj.size);
  return std::make_pair(std::move(trials), std::move(sizes));
}

// The decided object of a trial at `threshold`: the highest score if it clears it, else -1.
int Decide(const Trial& t, double threshold) {
  int best = -1;
  for (size_t m = 0; m < t.detections.size(); ++m) {
    if (t.detections[m].score >= threshold &&
        (best < 0 || t.detections[m].score > t.detections[best].score)) {
      best = static_cast<int>(m);
    }
  }
  return best;
}

double Accuracy(const std::vector<Trial>& trials, double threshold) {
  int right = 0;
  for (const Trial& t : trials) right += Decide(t, threshold) == t.truth;
  return trials.empty() ? 0 : static_cast<double>(right) / trials.size();
}

// The decision threshold a tuning set suggests: the middle of the widest gap between consecutive
// scores (each background-only image's best, each object image's true model) at or above the
// highest background-only score. Maximising accuracy instead put it between the background's top
// (25.6) and one object image whose pose the search missed (27.0), and test backgrounds scored
// 26.0-26.3: the widest gap is the largest margin to both populations.
double Tune(const std::vector<Trial>& trials) {
  double absent_max = -std::numeric_limits<double>::infinity();
  std::vector<double> scores;
  for (const Trial& t : trials) {
    if (t.truth < 0) {
      for (const vision::ViewsDetection& d : t.detections) {
        absent_max = std::max(absent_max, d.score);
      }
    } else {
      scores.push_back(t.detections[t.truth].score);
    }
  }
  scores.push_back(absent_max);
  std::sort(scores.begin(), scores.end());
  double gap = -1, threshold = absent_max;
  for (size_t i = 0; i + 1 < scores.size(); ++i) {
    if (scores[i] < absent_max || scores[i + 1] - scores[i] <= gap) continue;
    gap = scores[i + 1] - scores[i];
    threshold = 0.5 * (scores[i] + scores[i + 1]);
  }
  return threshold;
}

}  // namespace

absl::StatusOr<EmBenchResult> RunEmBench(const EmBenchOptions& options, std::ostream& progress) {
  EmBenchResult r;
  const uint64_t seed = options.seed;
  // Detector localisation on 15-feature renders.
  {
    ViewsSceneOptions o;
    const ViewsObject object = RandomViewsObject(15, kObjectSide, seed + 7);
    const std::vector<ViewsScene> scenes =
        RenderViews(&object, options.quick ? 5 : 20, o, seed + 8);
    int marks = 0, found = 0, detections = 0, matched = 0;
    double sum = 0, sum2 = 0;
    for (const ViewsScene& s : scenes) {
      absl::StatusOr<std::vector<Eigen::Vector2d>> d = Detect(s);
      if (!d.ok()) return d.status();
      detections += static_cast<int>(d->size());
      std::vector<bool> used(d->size(), false);
      for (const Eigen::Vector2d& p : s.points) {
        ++marks;
        double best = kDetectorRadiusPx;
        int at = -1;
        for (size_t k = 0; k < d->size(); ++k) {
          const double e = ((*d)[k] - p).norm();
          if (e < best) best = e, at = static_cast<int>(k);
        }
        if (at < 0) continue;
        ++found;
        if (!used[at]) ++matched, used[at] = true;
        sum += best;
        sum2 += best * best;
      }
    }
    r.detector_recall = static_cast<double>(found) / marks;
    r.detector_error_px_mean = found > 0 ? sum / found : 0;
    r.detector_error_px_rms = found > 0 ? std::sqrt(sum2 / found) : 0;
    r.detector_extra_per_image = static_cast<double>(detections - matched) / scenes.size();
    progress << absl::StrFormat("detector: recall %.3f, error %.3f px mean\n", r.detector_recall,
                                r.detector_error_px_mean);
  }
  const int objects = options.quick ? 2 : 5;
  progress << "learning 15-feature objects from 40 views...\n";
  absl::StatusOr<FeatureFigures> detected = LearnFigures(40, objects, seed, true, progress);
  if (!detected.ok()) return detected.status();
  r.learn_detected = *detected;
  absl::StatusOr<FeatureFigures> exact = LearnFigures(40, objects, seed, false, progress);
  if (!exact.ok()) return exact.status();
  r.learn_exact = *exact;
  for (int views : {5, 10, 20, 30, 40, 50}) {
    absl::StatusOr<FeatureFigures> f = LearnFigures(views, objects, seed + 10, false, progress);
    if (!f.ok()) return f.status();
    r.views_curve.push_back(*f);
    progress << absl::StrFormat("  %d views: %.3f %% of the size, %d/%d found, %d learned\n", views,
                                f->error_pct_size, f->found, f->true_features, f->learned_features);
  }
  const int images = options.quick ? 3 : 10;
  progress << "classification: tuning...\n";
  auto tuning = Classify(1000 + seed, images, progress);
  if (!tuning.ok()) return tuning.status();
  // Reported at the library's default, which the service uses; the threshold these tuning seeds
  // would choose is printed beside it, to show when the default needs choosing again.
  r.decision_threshold = vision::ViewsMatchOptions().decision_threshold;
  r.tuned_threshold = Tune(tuning->first);
  for (const Trial& t : tuning->first) {
    if (t.truth < 0) {
      double best = -std::numeric_limits<double>::infinity();
      for (const vision::ViewsDetection& d : t.detections) best = std::max(best, d.score);
      r.tuning_absent_scores.push_back(best);
    } else {
      r.tuning_present_scores.push_back(t.detections[t.truth].score);
    }
  }
  std::sort(r.tuning_absent_scores.begin(), r.tuning_absent_scores.end());
  std::sort(r.tuning_present_scores.begin(), r.tuning_present_scores.end());
  r.tuning_accuracy = Accuracy(tuning->first, r.decision_threshold);
  progress << "classification: test...\n";
  auto test = Classify(seed, images, progress);
  if (!test.ok()) return test.status();
  int present_right = 0, absent_right = 0, posed = 0;
  double ms = 0, detect_ms = 0;
  for (const Trial& t : test->first) {
    const int decided = Decide(t, r.decision_threshold);
    ms += t.ms;
    detect_ms += t.detect_ms;
    if (t.truth < 0) {
      ++r.absent_images;
      absent_right += decided < 0;
      continue;
    }
    ++r.present_images;
    if (decided != t.truth) continue;
    ++present_right;
    const vision::SE3& estimate = t.detections[decided].camera_from_object;
    const double deg = vision::RotationDistanceDeg(estimate.rotation(), t.pose.rotation());
    r.pose_error_deg += deg;
    r.pose_error_deg_max = std::max(r.pose_error_deg_max, deg);
    r.translation_error_pct_size +=
        100 * (estimate.translation() - t.pose.translation()).norm() / test->second[t.truth];
    ++posed;
  }
  const int total = r.present_images + r.absent_images;
  r.classification_accuracy = static_cast<double>(present_right + absent_right) / total;
  r.present_accuracy = static_cast<double>(present_right) / r.present_images;
  r.absent_accuracy = static_cast<double>(absent_right) / r.absent_images;
  if (posed > 0) r.pose_error_deg /= posed, r.translation_error_pct_size /= posed;
  r.classify_ms = ms / total;
  r.detect_ms = detect_ms / total;
  return r;
}

void PrintEmTable(const EmBenchResult& r, std::ostream& out) {
  out << absl::StrFormat(
      "detector: recall %.3f, error %.3f px mean, %.3f px rms, %.2f extra/image\n",
      r.detector_recall, r.detector_error_px_mean, r.detector_error_px_rms,
      r.detector_extra_per_image);
  out << absl::StrFormat("%-22s %6s %8s %10s %10s %8s %8s\n", "learning", "views", "objects",
                         "error %", "max %", "found", "learned");
  auto row = [&](const char* name, const FeatureFigures& f) {
    out << absl::StrFormat("%-22s %6d %8d %10.3f %10.3f %4d/%-3d %8d   %.3f s\n", name, f.views,
                           f.objects, f.error_pct_size, f.error_pct_size_max, f.found,
                           f.true_features, f.learned_features, f.learn_s);
  };
  row("detected points", r.learn_detected);
  row("exact points", r.learn_exact);
  for (const FeatureFigures& f : r.views_curve) row("  exact, views curve", f);
  out << absl::StrFormat(
      "classification (5 objects): accuracy %.3f (present %.3f of %d, absent %.3f of %d), "
      "threshold %.1f (the default; tuning accuracy %.3f, the tuning seeds' best %.1f)\n",
      r.classification_accuracy, r.present_accuracy, r.present_images, r.absent_accuracy,
      r.absent_images, r.decision_threshold, r.tuning_accuracy, r.tuned_threshold);
  out << absl::StrFormat("pose: %.3f deg mean, %.3f deg max, translation %.3f %% of size\n",
                         r.pose_error_deg, r.pose_error_deg_max, r.translation_error_pct_size);
  out << absl::StrFormat(
      "times: learn %.3f s per object, classify %.1f ms per image (+ detect %.1f)\n",
      r.learn_detected.learn_s, r.classify_ms, r.detect_ms);
}

std::string EmJson(const EmBenchResult& r, const std::string& command) {
  JsonWriter json;
  auto figures = [&](const FeatureFigures& f) {
    json.IntField("views", f.views)
        .IntField("objects", f.objects)
        .NumberField("error_pct_size", f.error_pct_size)
        .NumberField("error_pct_size_max", f.error_pct_size_max)
        .IntField("true_features", f.true_features)
        .IntField("found", f.found)
        .IntField("learned_features", f.learned_features)
        .NumberField("learn_s", f.learn_s);
  };
  json.BeginObject()
      .StringField("suite", "em")
      .StringField("command", command)
      .NumberField("feature_error_pct_size", r.learn_detected.error_pct_size)
      .NumberField("classification_accuracy", r.classification_accuracy)
      .NumberField("pose_error_deg", r.pose_error_deg)
      .NumberField("learn_s", r.learn_detected.learn_s)
      .NumberField("classify_ms", r.classify_ms);
  json.BeginObject("detector")
      .NumberField("recall", r.detector_recall)
      .NumberField("error_px_mean", r.detector_error_px_mean)
      .NumberField("error_px_rms", r.detector_error_px_rms)
      .NumberField("extra_per_image", r.detector_extra_per_image)
      .EndObject();
  json.BeginObject("learn_detected");
  figures(r.learn_detected);
  json.EndObject().BeginObject("learn_exact");
  figures(r.learn_exact);
  json.EndObject().BeginArray("views_curve");
  for (const FeatureFigures& f : r.views_curve) {
    json.BeginObject();
    figures(f);
    json.EndObject();
  }
  json.EndArray()
      .BeginObject("classification")
      .NumberField("decision_threshold", r.decision_threshold)
      .NumberField("tuning_accuracy", r.tuning_accuracy)
      .NumberField("tuned_threshold", r.tuned_threshold)
      .BeginArray("tuning_absent_scores");
  for (double v : r.tuning_absent_scores) json.Number(v);
  json.EndArray().BeginArray("tuning_present_scores");
  for (double v : r.tuning_present_scores) json.Number(v);
  json.EndArray()
      .IntField("present_images", r.present_images)
      .IntField("absent_images", r.absent_images)
      .NumberField("present_accuracy", r.present_accuracy)
      .NumberField("absent_accuracy", r.absent_accuracy)
      .NumberField("pose_error_deg_max", r.pose_error_deg_max)
      .NumberField("translation_error_pct_size", r.translation_error_pct_size)
      .NumberField("detect_ms", r.detect_ms)
      .EndObject()
      .EndObject();
  return json.str();
}

}  // namespace bench
