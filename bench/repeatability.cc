#include "bench/repeatability.h"

#include <cmath>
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

std::vector<Point> Ours(const cv::Mat& gray, int max_points) {
  std::vector<Point> points;
  for (const vision::ScaleKeypoint& k : vision::DetectPlanarKeypoints(gray, max_points)) {
    points.push_back({{k.x, k.y}, k.sigma});
  }
  return points;
}

std::vector<Point> Sift(const cv::Ptr<cv::SIFT>& sift, const cv::Mat& gray) {
  std::vector<cv::KeyPoint> keypoints;
  sift->detect(gray, keypoints);
  std::vector<Point> points;
  for (const cv::KeyPoint& k : keypoints) points.push_back({k.pt, k.size});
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
  const cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
  std::vector<std::vector<Point>> ours_models, sift_models;
  for (const ModelImage& m : suite->models) {
    ours_models.push_back(Ours(m.gray, planar.max_model_features));
    sift_models.push_back(Sift(sift, m.gray));
  }
  std::vector<std::string> order;
  std::map<std::string, std::pair<Sums, Sums>> sums;  // condition -> (ours, sift)
  for (const Scene& scene : suite->scenes) {
    if (scene.objects.size() != 1 || !Measured(scene.condition)) continue;
    const PlacedObject& object = scene.objects[0];
    const cv::Size model_size = suite->models[object.model].gray.size();
    if (!sums.contains(scene.condition)) {
      order.push_back(scene.condition);
      progress << "[repeatability] " << scene.condition << "\n";
    }
    auto& [ours, peer] = sums[scene.condition];
    double inside = 0;
    const double r_ours =
        Repeatability(ours_models[object.model], Ours(scene.gray, planar.max_scene_features),
                      object.homography, model_size, scene.gray.size(), &inside);
    ours.Add(r_ours, ours_models[object.model].size(), inside);
    const double r_sift = Repeatability(sift_models[object.model], Sift(sift, scene.gray),
                                        object.homography, model_size, scene.gray.size(), &inside);
    peer.Add(r_sift, sift_models[object.model].size(), inside);
  }
  std::vector<RepeatabilityRow> rows;
  for (const std::string& condition : order) {
    const auto& [ours, peer] = sums.at(condition);
    rows.push_back({condition, std::max(ours.scenes, peer.scenes), ours.Mean(), peer.Mean()});
  }
  return rows;
}

void PrintRepeatabilityTable(const std::vector<RepeatabilityRow>& rows, std::ostream& out) {
  out << "Corner repeatability (repeated / min(visible model points, scene points on the "
         "object));\n"
         "points: mean per model image / inside the object in the scene.\n\n";
  out << absl::StrFormat("%-18s %6s  %12s %14s  %12s %14s\n", "condition", "scenes", "ours",
                         "ours points", "sift", "sift points");
  for (const RepeatabilityRow& r : rows) {
    out << absl::StrFormat("%-18s %6d  %11.1f%% %6.0f / %-6.0f  %11.1f%% %6.0f / %-6.0f\n",
                           r.condition, r.scenes, 100 * r.ours.repeatability, r.ours.model_points,
                           r.ours.scene_points, 100 * r.sift.repeatability, r.sift.model_points,
                           r.sift.scene_points);
  }
}

std::string RepeatabilityJson(const std::vector<RepeatabilityRow>& rows,
                              const std::string& command) {
  JsonWriter json;
  json.BeginObject().StringField("suite", "repeatability").BeginObject("conditions");
  for (const RepeatabilityRow& r : rows) {
    json.BeginObject(r.condition).IntField("scenes", r.scenes);
    for (const auto& [name, d] : {std::pair{"ours", r.ours}, std::pair{"sift", r.sift}}) {
      json.BeginObject(name)
          .NumberField("repeatability", d.repeatability)
          .NumberField("model_points", d.model_points)
          .NumberField("scene_points", d.scene_points)
          .EndObject();
    }
    json.EndObject();
  }
  json.EndObject().BeginObject("run").StringField("command", command).EndObject().EndObject();
  return json.str() + "\n";
}

}  // namespace bench
