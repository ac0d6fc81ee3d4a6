#include "bench/repeatability.h"

#include <cmath>
#include <limits>
#include <map>

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "bench/json_writer.h"
#include "vision/planar/planar_recognizer.h"

namespace bench {
namespace {

constexpr double kPositionTolerancePx = 1.5;
const double kScaleTolerance = std::sqrt(2.0);

// One detector's points in one image: position and scale (any unit proportional to sigma).
struct Point {
  cv::Point2d at;
  double scale = 0;
};

std::vector<Point> Ours(const cv::Mat& gray, int max_points, const vision::PlanarOptions& options) {
  std::vector<Point> points;
  for (const vision::ScaleKeypoint& k : vision::DetectPlanarKeypoints(gray, max_points, options)) {
    points.push_back({{k.x, k.y}, k.sigma});
  }
  return points;
}

// SIFT's keypoints: all, and those from its octave 0 up (OpenCV packs the octave, -1 for the
// doubled input, in the low byte of KeyPoint::octave).
struct SiftPoints {
  std::vector<Point> all, undoubled;
};
SiftPoints Sift(const cv::Ptr<cv::SIFT>& sift, const cv::Mat& gray) {
  std::vector<cv::KeyPoint> keypoints;
  sift->detect(gray, keypoints);
  SiftPoints points;
  for (const cv::KeyPoint& k : keypoints) {
    points.all.push_back({k.pt, k.size});
    if (static_cast<signed char>(k.octave & 255) >= 0) points.undoubled.push_back({k.pt, k.size});
  }
  return points;
}

// Where H maps `p`, and its local scale sqrt(|det J|) there; false behind the camera.
bool Project(const cv::Matx33d& h, cv::Point2d p, cv::Point2d* out, double* scale) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1);
  if (!(q[2] > 1e-12)) return false;
  *out = {q[0] / q[2], q[1] / q[2]};
  *scale = std::sqrt(std::abs(cv::determinant(h)) / std::pow(q[2], 3));
  return true;
}

// Repeatability of one detector on one scene (see the header), or NaN when either side is empty.
double Repeatability(const std::vector<Point>& model, const std::vector<Point>& scene,
                     const cv::Matx33d& h, cv::Size model_size, cv::Size scene_size,
                     double* scene_inside) {
  std::vector<cv::Point2f> outline;
  for (cv::Point2d c : {cv::Point2d(0, 0), cv::Point2d(model_size.width - 1, 0),
                        cv::Point2d(model_size.width - 1, model_size.height - 1),
                        cv::Point2d(0, model_size.height - 1)}) {
    cv::Point2d q;
    double s;
    if (!Project(h, c, &q, &s)) return NAN;
    outline.emplace_back(static_cast<float>(q.x), static_cast<float>(q.y));
  }
  std::vector<const Point*> candidates;
  for (const Point& p : scene) {
    const cv::Point2f at(static_cast<float>(p.at.x), static_cast<float>(p.at.y));
    if (cv::pointPolygonTest(outline, at, false) >= 0) candidates.push_back(&p);
  }
  *scene_inside = static_cast<double>(candidates.size());
  const cv::Rect2d frame(0, 0, scene_size.width, scene_size.height);
  int visible = 0, repeated = 0;
  for (const Point& m : model) {
    cv::Point2d predicted;
    double s;
    if (!Project(h, m.at, &predicted, &s) || !frame.contains(predicted)) continue;
    ++visible;
    const double tolerance = kPositionTolerancePx * std::max(1.0, s);
    for (const Point* c : candidates) {
      const double ratio = c->scale / (s * m.scale);
      if (cv::norm(c->at - predicted) <= tolerance && ratio <= kScaleTolerance &&
          ratio >= 1 / kScaleTolerance) {
        ++repeated;
        break;
      }
    }
  }
  const int denominator = std::min<int>(visible, static_cast<int>(candidates.size()));
  return denominator > 0 ? static_cast<double>(repeated) / denominator : NAN;
}

bool Measured(const std::string& condition) {
  for (const char* prefix : {"scale_", "rotation_", "illumination_", "tilt_"}) {
    if (absl::StartsWith(condition, prefix)) return true;
  }
  return false;
}

struct Sums {
  int scenes = 0;
  double repeatability = 0, model_points = 0, scene_points = 0;
  // One scene's figures; a NaN repeatability (nothing to compare) is left out.
  void Add(double r, size_t model, double scene) {
    if (!std::isfinite(r)) return;
    ++scenes;
    repeatability += r;
    model_points += static_cast<double>(model);
    scene_points += scene;
  }
  DetectorRepeatability Mean() const {
    if (scenes == 0) return {NAN, NAN, NAN};
    return {repeatability / scenes, model_points / scenes, scene_points / scenes};
  }
};

}  // namespace

absl::StatusOr<std::vector<RepeatabilityRow>> RunRepeatability(const SyntheticOptions& options,
                                                               std::ostream& progress) {
  cv::setNumThreads(1);  // as the planar bench: per-core figures
  absl::StatusOr<Suite> suite = MakeSyntheticSuite(options);
  if (!suite.ok()) return suite.status();
  const vision::PlanarOptions planar;
  vision::PlanarOptions doubled;
  doubled.upsample_max_pixels = std::numeric_limits<double>::infinity();
  const cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
  constexpr size_t kDetectors = kRepeatabilityDetectors.size();
  // Every detector's points in `gray`, a model image or a scene, in kRepeatabilityDetectors'
  // order; SIFT detects once for both of its entries.
  const auto detect = [&](const cv::Mat& gray, bool model) {
    const int max_points = model ? planar.max_model_features : planar.max_scene_features;
    SiftPoints sift_points = Sift(sift, gray);
    return std::array<std::vector<Point>, kDetectors>{
        Ours(gray, max_points, planar), Ours(gray, max_points, doubled),
        std::move(sift_points.all), std::move(sift_points.undoubled)};
  };
  std::vector<std::array<std::vector<Point>, kDetectors>> models;
  for (const ModelImage& m : suite->models) models.push_back(detect(m.gray, true));
  std::vector<std::string> order;
  std::map<std::string, std::array<Sums, kDetectors>> sums;  // condition -> per detector
  for (const Scene& scene : suite->scenes) {
    if (scene.objects.size() != 1 || !Measured(scene.condition)) continue;
    const PlacedObject& object = scene.objects[0];
    const cv::Size model_size = suite->models[object.model].gray.size();
    if (!sums.contains(scene.condition)) {
      order.push_back(scene.condition);
      progress << "[repeatability] " << scene.condition << "\n";
    }
    std::array<Sums, kDetectors>& condition = sums[scene.condition];
    const std::array<std::vector<Point>, kDetectors> found = detect(scene.gray, false);
    for (size_t d = 0; d < kDetectors; ++d) {
      const std::vector<Point>& model = models[object.model][d];
      double inside = 0;
      const double r = Repeatability(model, found[d], object.homography, model_size,
                                     scene.gray.size(), &inside);
      condition[d].Add(r, model.size(), inside);
    }
  }
  std::vector<RepeatabilityRow> rows;
  for (const std::string& condition : order) {
    RepeatabilityRow row{.condition = condition};
    for (size_t d = 0; d < kDetectors; ++d) {
      const Sums& s = sums.at(condition)[d];
      row.scenes = std::max(row.scenes, s.scenes);
      row.detectors[d] = s.Mean();
    }
    rows.push_back(row);
  }
  return rows;
}

void PrintRepeatabilityTable(const std::vector<RepeatabilityRow>& rows, std::ostream& out) {
  out << "Corner repeatability (repeated / min(visible model points, scene points on the "
         "object));\n"
         "points: mean per model image / inside the object in the scene.\n\n";
  out << absl::StrFormat("%-18s %6s", "condition", "scenes");
  for (const char* name : kRepeatabilityDetectors) {
    out << absl::StrFormat("  %15s %-15s", name, "points");
  }
  out << "\n";
  for (const RepeatabilityRow& r : rows) {
    out << absl::StrFormat("%-18s %6d", r.condition, r.scenes);
    for (const DetectorRepeatability& d : r.detectors) {
      out << absl::StrFormat("  %14.1f%% %6.0f / %-6.0f", 100 * d.repeatability, d.model_points,
                             d.scene_points);
    }
    out << "\n";
  }
}

std::string RepeatabilityJson(const std::vector<RepeatabilityRow>& rows,
                              const std::string& command) {
  JsonWriter json;
  json.BeginObject().StringField("suite", "repeatability").BeginObject("conditions");
  for (const RepeatabilityRow& r : rows) {
    json.BeginObject(r.condition).IntField("scenes", r.scenes);
    for (size_t d = 0; d < kRepeatabilityDetectors.size(); ++d) {
      json.BeginObject(kRepeatabilityDetectors[d])
          .NumberField("repeatability", r.detectors[d].repeatability)
          .NumberField("model_points", r.detectors[d].model_points)
          .NumberField("scene_points", r.detectors[d].scene_points)
          .EndObject();
    }
    json.EndObject();
  }
  json.EndObject().BeginObject("run").StringField("command", command).EndObject().EndObject();
  return json.str() + "\n";
}

}  // namespace bench
