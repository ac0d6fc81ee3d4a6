#include "bench/track_runner.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <utility>

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <sstream>
#include <thread>

#include <grpcpp/client_context.h>
#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "bench/json_writer.h"
#include "bench/track_dataset.h"
#include "bench/track_rapid.h"
#include "bench/track_scenes.h"
#include "recognition/v1/recognition.grpc.pb.h"
#include "server/server.h"
#include "store/sqlite_model_store.h"
#include "vision/planar/planar_pose.h"
#include "vision/planar/planar_recognizer.h"
#include "vision/tracking/edge_tracker.h"
#include "vision/tracking/track_session.h"

namespace bench {

namespace {

using Clock = std::chrono::steady_clock;

// TrackStream's paced frame rate, one stream (4 streams: a quarter each).
constexpr double kPacedFps = 240;

// One sequence as every pipeline sees it.
struct Sequence {
  std::string name;
  std::vector<cv::Mat> frames;  // CV_8UC1
  std::vector<vision::SE3> gt;
  std::optional<vision::PinholeCamera> camera;
  vision::CadModel model;
  // The face the recogniser learns: its picture, its corners in the picture, their CAD points.
  cv::Mat face;
  std::array<vision::Point2d, 4> face_pixels;
  std::array<Eigen::Vector3d, 4> face_points;
  std::vector<bool> visible;  // empty: always
  std::string cao_path;       // datasets: the model file, for learning through the service
  int frames_dropped_between = 0;  // of the recorded frames, before each frame after the first
};

// The planar model and catalogue of a sequence's face, and the detector the session uses.
struct FaceDetector {
  std::shared_ptr<const vision::PlanarCatalogue> catalogue;
  std::optional<vision::PlanarObjectFrame> frame;

  vision::PoseDetector Detector(const vision::PinholeCamera& camera) const {
    return [this, camera](const cv::Mat& gray, const vision::StopRequested& stop)
               -> absl::StatusOr<std::optional<vision::SE3>> {
      absl::StatusOr<std::optional<vision::PlanarPose>> found =
          vision::FindPlanarPose(*catalogue, 0, *frame, camera, gray, stop);
      if (!found.ok()) return found.status();
      if (!found->has_value()) return std::nullopt;
      return (*found)->camera_from_object;
    };
  }
};

absl::StatusOr<FaceDetector> LearnFace(const Sequence& s) {
  absl::StatusOr<vision::PlanarModel> model =
      vision::LearnPlanarModel(s.face, (s.face_points[1] - s.face_points[0]).norm());
  if (!model.ok()) return model.status();
  for (int i = 0; i < 4; ++i) {
    model->image_points.push_back(s.face_pixels[i]);
    const Eigen::Vector3d& p = s.face_points[i];
    model->cad_points.push_back({p.x(), p.y(), p.z()});
  }
  FaceDetector out;
  absl::StatusOr<vision::PlanarObjectFrame> frame = vision::PlanarObjectFrame::Create(*model);
  if (!frame.ok()) return frame.status();
  out.frame = *frame;
  absl::StatusOr<std::shared_ptr<const vision::PlanarCatalogue>> catalogue =
      vision::PlanarCatalogue::Build(
          {{"face", std::make_shared<const vision::PlanarModel>(*std::move(model))}},
          vision::DescriptorKind::kPhase);
  if (!catalogue.ok()) return catalogue.status();
  out.catalogue = *catalogue;
  return out;
}

// The face of `model` seen in the first frame with the most interest points, rectified from it by
// the ground truth at the frame's own resolution along the face's least foreshortened edge: the
// "learn one textured face from frame 1" of issue 7.
absl::Status RectifyFace(Sequence& s) {
  const vision::PinholeCamera& camera = *s.camera;
  size_t best_corners = 0;
  for (const std::vector<int>& face : s.model.faces) {
    if (face.size() != 4) continue;
    // The .cao order runs counter-clockwise seen from outside; the picture's corners (top-left,
    // top-right, bottom-right, bottom-left) run clockwise on screen, so the face's vertices are
    // taken backwards: the picture then reads as seen, not mirrored.
    std::array<Eigen::Vector3d, 4> points;
    std::vector<cv::Point2f> to;
    for (int i = 0; i < 4; ++i) {
      points[i] = s.model.points[face[(4 - i) % 4]];
      const Eigen::Vector3d p = s.gt[0] * points[i];
      if (p.z() <= 0) break;
      const Eigen::Vector2d uv = camera.Project(p);
      to.emplace_back(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
    }
    // Seen from outside only: then the reversed order is clockwise on screen, a positive signed
    // area with image y pointing down.
    if (to.size() != 4 || cv::contourArea(to, true) <= 0) continue;
    double px_per_m = 0;
    for (int i = 0; i < 4; ++i) {
      px_per_m = std::max(px_per_m, cv::norm(to[(i + 1) % 4] - to[i]) /
                                        (points[(i + 1) % 4] - points[i]).norm());
    }
    const int w = static_cast<int>(std::lround((points[1] - points[0]).norm() * px_per_m));
    const int h = static_cast<int>(std::lround((points[3] - points[0]).norm() * px_per_m));
    const std::vector<cv::Point2f> from = {
        {0, 0}, {float(w), 0}, {float(w), float(h)}, {0, float(h)}};
    cv::Mat rectified;
    cv::warpPerspective(s.frames[0], rectified, cv::getPerspectiveTransform(from, to),
                        cv::Size(w, h), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP);
    const size_t corners =
        vision::DetectPlanarKeypoints(rectified, vision::PlanarOptions{}.max_model_features).size();
    if (corners <= best_corners) continue;
    best_corners = corners;
    s.face = rectified;
    s.face_points = points;
    s.face_pixels = {vision::Point2d{0, 0}, vision::Point2d{double(w), 0},
                     vision::Point2d{double(w), double(h)}, vision::Point2d{0, double(h)}};
  }
  if (best_corners == 0) {
    return absl::FailedPreconditionError("no textured quad face in view in frame 1");
  }

  return absl::OkStatus();
}

absl::StatusOr<Sequence> FromDataset(const std::string& dir, double principal_point_offset_px) {
  absl::StatusOr<TrackDataset> data = LoadTrackDataset(dir);
  if (!data.ok()) return data.status();
  if (data->gt_poses.size() != data->frame_paths.size()) {
    return absl::FailedPreconditionError(absl::StrCat(dir, ": the bench needs ground truth"));
  }
  Sequence s;
  s.name = std::filesystem::path(dir).filename().string();
  const vision::CameraFile& k = data->camera_file;
  absl::StatusOr<vision::PinholeCamera> camera = vision::PinholeCamera::Create(
      k.fx, k.fy, k.cx + principal_point_offset_px, k.cy + principal_point_offset_px,
      k.distortion, k.width, k.height);
  if (!camera.ok()) return camera.status();
  s.camera = *camera;
  for (const std::string& path : data->frame_paths) {
    cv::Mat gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (gray.empty()) return absl::InvalidArgumentError(absl::StrCat("cannot read ", path));
    s.frames.push_back(gray);
  }
  s.gt = data->gt_poses;
  s.model = data->model;
  s.cao_path = data->model_path;
  if (absl::Status st = RectifyFace(s); !st.ok()) return st;
  return s;
}

absl::StatusOr<Sequence> Rendered(TrackCondition condition, int seed, bool quick) {
  TrackSceneOptions options;
  options.condition = condition;
  options.seed = seed;
  if (quick) options.frames = 40;
  absl::StatusOr<TrackSequence> r = RenderTrackSequence(options);
  if (!r.ok()) return r.status();
  Sequence s;
  s.name = r->name;
  s.frames = std::move(r->frames);
  s.gt = std::move(r->gt_poses);
  s.camera = r->camera;
  s.model = std::move(r->model);
  s.face = r->face_image;
  const double w = s.face.cols, h = s.face.rows;
  // face_corners sit at the outer edges of the picture's corner pixels.
  s.face_pixels = {vision::Point2d{-0.5, -0.5}, vision::Point2d{w - 0.5, -0.5},
                   vision::Point2d{w - 0.5, h - 0.5}, vision::Point2d{-0.5, h - 0.5}};
  for (int i = 0; i < 4; ++i) s.face_points[i] = r->face_corners[i];
  s.visible = std::move(r->object_visible);
  return s;
}

// Keeps every `step`-th frame of `s` (the first among them), the ones between dropped.
void DropFrames(int step, Sequence& s) {
  if (step <= 1) return;
  size_t kept = 0;
  for (size_t i = 0; i < s.frames.size(); i += step, ++kept) {
    s.frames[kept] = s.frames[i];
    s.gt[kept] = s.gt[i];
    if (!s.visible.empty()) s.visible[kept] = s.visible[i];
  }
  s.frames.resize(kept);
  s.gt.resize(kept);
  if (!s.visible.empty()) s.visible.resize(kept);
  s.frames_dropped_between = step - 1;
  s.name = absl::StrCat(s.name, "_every_", step);
}

double CornerError(const Sequence& s, const vision::SE3& estimate, const vision::SE3& truth) {
  double sum = 0;
  for (const Eigen::Vector3d& p : s.model.points) {
    sum += (s.camera->Project(estimate * p) - s.camera->Project(truth * p)).norm();
  }
  return sum / static_cast<double>(s.model.points.size());
}

void AddFrame(const Sequence& s, int i, const std::optional<vision::SE3>& estimate,
              TrackFigures& f) {
  ++f.frames;
  if (!estimate.has_value()) {
    f.corner_error_px.push_back(std::numeric_limits<double>::infinity());
    return;
  }
  ++f.tracked;
  const double r = vision::RotationDistanceDeg(estimate->rotation(), s.gt[i].rotation());
  const double t = (estimate->translation() - s.gt[i].translation()).norm() * 1000;
  const double c = CornerError(s, *estimate, s.gt[i]);
  if (i == 0) {
    f.first_rotation_error_deg = r;
    f.first_translation_error_mm = t;
  }
  f.rotation_error_deg_mean += r;
  f.translation_error_mm_mean += t;
  f.corner_error_px_mean += c;
  f.rotation_error_deg_max = std::max(f.rotation_error_deg_max, r);
  f.translation_error_mm_max = std::max(f.translation_error_mm_max, t);
  f.corner_error_px_max = std::max(f.corner_error_px_max, c);
  f.corner_error_px.push_back(c);
}

void Finish(TrackFigures& f, double ms_sum, int timed) {
  if (f.tracked > 0) {
    f.rotation_error_deg_mean /= f.tracked;
    f.translation_error_mm_mean /= f.tracked;
    f.corner_error_px_mean /= f.tracked;
  }
  f.ms_per_frame = timed > 0 ? ms_sum / timed : 0;
}

// Our session over the sequence: from `initial`, or from the recogniser's pose when nullopt.
TrackFigures RunOurs(const Sequence& s, const FaceDetector& detector,
                     std::optional<vision::SE3> initial,
                     const vision::TrackSessionOptions& options) {
  vision::TrackSession session(vision::EdgeTracker(s.model, *s.camera),
                               detector.Detector(*s.camera), initial, options);
  TrackFigures f;
  double ms = 0;
  int timed = 0;
  for (size_t i = 0; i < s.frames.size(); ++i) {
    const Clock::time_point start = Clock::now();
    absl::StatusOr<vision::TrackStep> step =
        session.Step(s.frames[i], {}, i > 0 ? s.frames_dropped_between : 0);
    const double elapsed = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    const bool tracked = step.ok() && step->state == vision::TrackState::kTracking;
    if (step.ok() && step->detected) {
      ++f.detections;
    } else {
      ms += elapsed;
      ++timed;
    }
    AddFrame(s, static_cast<int>(i), tracked ? std::optional(step->pose) : std::nullopt, f);
  }
  Finish(f, ms, timed);
  return f;
}

// From `f`'s per-frame errors (infinite when not tracked): the frames reported tracked while the
// box was hidden, and the frames from its reappearance until it is tracked within 2 px again.
void RecordOcclusion(const Sequence& s, const TrackFigures& f, TrackSequenceResult& result) {
  for (size_t i = 0; i < s.visible.size(); ++i) {
    if (!s.visible[i] && std::isfinite(f.corner_error_px[i])) ++result.tracking_while_hidden;
  }
  const auto last_hidden = std::find(s.visible.rbegin(), s.visible.rend(), false);
  if (last_hidden == s.visible.rend()) return;
  const size_t back = static_cast<size_t>(s.visible.rend() - last_hidden);  // first visible
  for (size_t i = back; i < f.corner_error_px.size(); ++i) {
    if (f.corner_error_px[i] < 2) {
      result.recovery_frames = static_cast<int>(i - back);
      return;
    }
  }
}

// rapid from the first frame's ground truth, each frame from the last pose, as its sample runs.
TrackFigures RunRapid(const Sequence& s, const RapidOptions& options) {
  TrackFigures f;
  absl::StatusOr<RapidTracker> rapid =
      RapidTracker::Create(s.model, *s.camera, RapidKind::kRapid, options);
  vision::SE3 pose = s.gt[0];
  double ms = 0;
  for (size_t i = 0; i < s.frames.size(); ++i) {
    std::optional<vision::SE3> estimate;
    if (rapid.ok()) {
      const Clock::time_point start = Clock::now();
      absl::StatusOr<vision::SE3> tracked = rapid->Track(s.frames[i], pose);
      ms += std::chrono::duration<double, std::milli>(Clock::now() - start).count();
      if (tracked.ok()) {
        pose = *tracked;
        estimate = pose;
      }
    }
    AddFrame(s, static_cast<int>(i), estimate, f);
  }
  Finish(f, ms, static_cast<int>(s.frames.size()));
  return f;
}

absl::StatusOr<TrackSequenceResult> RunSequence(const Sequence& s,
                                                const vision::TrackSessionOptions& options,
                                                std::ostream& progress) {
  absl::StatusOr<FaceDetector> detector = LearnFace(s);
  if (!detector.ok()) return detector.status();
  TrackSequenceResult result;
  result.name = s.name;
  absl::StatusOr<std::optional<vision::SE3>> initial =
      detector->Detector(*s.camera)(s.frames[0], {});
  if (!initial.ok()) return initial.status();
  // The errors of a first-frame pose: rotation in degrees, translation in millimetres.
  const auto first_frame_errors = [&](const vision::SE3& pose, double* deg, double* mm) {
    *deg = vision::RotationDistanceDeg(pose.rotation(), s.gt[0].rotation());
    *mm = (pose.translation() - s.gt[0].translation()).norm() * 1000;
  };
  if (initial->has_value()) {
    first_frame_errors(**initial, &result.initial_rotation_error_deg,
                       &result.initial_translation_error_mm);
    absl::StatusOr<std::optional<vision::SE3>> aligned =
        vision::AlignToEdges(s.model, *s.camera, s.frames[0], **initial);
    if (!aligned.ok()) return aligned.status();
    if (aligned->has_value()) {
      first_frame_errors(**aligned, &result.aligned_rotation_error_deg,
                         &result.aligned_translation_error_mm);
    }
  }
  result.pipelines["ours"] = RunOurs(s, *detector, s.gt[0], options);
  RecordOcclusion(s, result.pipelines["ours"], result);
  result.pipelines["ours_from_recognition"] = RunOurs(s, *detector, std::nullopt, options);
  result.pipelines["rapid"] = RunRapid(s, RapidOptions{});
  // The settings of OpenCV's Python sample (track_marker.py): 40 lines of radius 10.
  result.pipelines["rapid_sample"] =
      RunRapid(s, RapidOptions{.num_lines = 40, .search_radius_px = 10});
  progress << absl::StrFormat("%-28s %-22s %7s %9s %9s %9s %9s %8s\n", s.name, "pipeline",
                              "tracked", "rot deg", "trans mm", "px mean", "px max", "ms/frame");
  for (const auto& [name, f] : result.pipelines) {
    progress << absl::StrFormat("%-28s %-22s %3d/%-3d %9.3f %9.3f %9.3f %9.3f %8.3f\n", "", name,
                                f.tracked, f.frames, f.rotation_error_deg_mean,
                                f.translation_error_mm_mean, f.corner_error_px_mean,
                                f.corner_error_px_max, f.ms_per_frame);
  }
  progress << absl::StrFormat(
      "%-28s initial pose from recognition: homography %.3f deg, %.3f mm; aligned to the edges "
      "(EstimatePose) %.3f deg, %.3f mm\n",
      "", result.initial_rotation_error_deg, result.initial_translation_error_mm,
      result.aligned_rotation_error_deg, result.aligned_translation_error_mm);
  if (!s.visible.empty() && std::count(s.visible.begin(), s.visible.end(), false) > 0) {
    progress << absl::StrFormat("%-28s recovery %d frames after reappearing; %d hidden frames "
                                "reported tracking\n",
                                "", result.recovery_frames, result.tracking_while_hidden);
  }
  return result;
}

void FiguresJson(JsonWriter& json, const TrackFigures& f) {
  json.NumberField("rotation_error_deg_mean", f.rotation_error_deg_mean)
      .NumberField("rotation_error_deg_max", f.rotation_error_deg_max)
      .NumberField("translation_error_mm_mean", f.translation_error_mm_mean)
      .NumberField("translation_error_mm_max", f.translation_error_mm_max)
      .NumberField("corner_error_px_mean", f.corner_error_px_mean)
      .NumberField("corner_error_px_max", f.corner_error_px_max)
      .NumberField("ms_per_frame", f.ms_per_frame)
      .IntField("frames", f.frames)
      .IntField("tracked", f.tracked)
      .IntField("detections", f.detections)
      .NumberField("first_rotation_error_deg", f.first_rotation_error_deg)
      .NumberField("first_translation_error_mm", f.first_translation_error_mm);
  json.BeginArray("corner_error_px");
  for (double c : f.corner_error_px) json.Number(c);
  json.EndArray();
}

// Writes the object "stream" of `stream`'s figures.
void StreamJson(JsonWriter& json, const StreamFigures& stream) {
  json.BeginObject("stream")
      .IntField("frames_per_stream", stream.frames_per_stream)
      .NumberField("fps_one_stream", stream.fps_one_stream)
      .NumberField("fps_per_stream_4", stream.fps_per_stream_4);
  // Keys "[server_]p50_latency_ms[_4[_staggered]]" and the same for p99.
  const auto latency = [&json](const char* side, const char* run, const LatencyMs& l) {
    json.NumberField(absl::StrCat(side, "p50_latency_ms", run), l.p50)
        .NumberField(absl::StrCat(side, "p99_latency_ms", run), l.p99);
  };
  latency("", "", stream.latency);
  latency("", "_4", stream.latency_4);
  latency("", "_4_staggered", stream.latency_4_staggered);
  latency("server_", "", stream.server_latency);
  latency("server_", "_4", stream.server_latency_4);
  latency("server_", "_4_staggered", stream.server_latency_4_staggered);
  json.NumberField("paced_fps", kPacedFps)
      .IntField("dropped_frames", static_cast<long long>(stream.dropped_frames))
      .IntField("flood_answers", stream.flood_answers)
      .IntField("flood_tracked", stream.flood_tracked)
      .NumberField("rss_growth_first_flood_mb", stream.rss_growth_first_flood_mb)
      .IntField("tracked_fraction_pct", stream.tracked_fraction_pct)
      .NumberField("rss_growth_mb", stream.rss_growth_mb);
  latency("server_", "_flood", stream.flood_server_latency);
  json.IntField("flood_in_frame_answers", stream.flood_in_frame_answers)
      .IntField("flood_in_frame_tracked", stream.flood_in_frame_tracked);
  latency("server_", "_flood_in_frame", stream.flood_in_frame_server_latency);
  for (const bool background : {false, true}) {
    const LossFigures& f = background ? stream.losses_background : stream.losses_inline;
    json.BeginObject(background ? "losses_background_detection" : "losses_inline_detection");
    latency("", "", f.latency);
    latency("server_", "", f.server_latency);
    json.IntField("answers", f.answers)
        .IntField("tracked_while_hidden", f.tracked_while_hidden)
        .NumberField("recovery_frames_mean", f.recovery_frames_mean)
        .IntField("recovery_frames_max", f.recovery_frames_max)
        .EndObject();
  }
  json.EndObject();
}

}  // namespace

absl::StatusOr<TrackBenchResult> RunTrackBench(const TrackBenchOptions& options,
                                               std::ostream& progress) {
  if (options.frame_step < 1) return absl::InvalidArgumentError("the frame step must be >= 1");
  vision::TrackSessionOptions session;
  if (options.extra_levels_after_drop.has_value()) {
    session.extra_levels_after_drop = *options.extra_levels_after_drop;
  }
  cv::setNumThreads(1);  // one thread for every pipeline
  TrackBenchResult out;
  for (const std::string& dir : options.datasets) {
    absl::StatusOr<Sequence> s = FromDataset(dir, options.principal_point_offset_px);
    if (!s.ok()) return s.status();
    DropFrames(options.frame_step, *s);
    absl::StatusOr<TrackSequenceResult> r = RunSequence(*s, session, progress);
    if (!r.ok()) return r.status();
    out.sequences.push_back(*std::move(r));
  }
  if (options.synthetic) {
    for (TrackCondition condition : kAllTrackConditions) {
      absl::StatusOr<Sequence> s = Rendered(condition, options.synthetic_seed, options.quick);
      if (!s.ok()) return s.status();
      DropFrames(options.frame_step, *s);
      absl::StatusOr<TrackSequenceResult> r = RunSequence(*s, session, progress);
      if (!r.ok()) return r.status();
      out.sequences.push_back(*std::move(r));
    }
  }
  return out;
}

std::string TrackBenchJson(const TrackBenchResult& result, const StreamFigures* stream) {
  JsonWriter json;
  json.BeginObject().StringField("suite", "track");
  if (!result.sequences.empty()) {
    json.StringField("dataset", result.sequences.front().name).BeginObject("pipelines");
    for (const auto& [name, f] : result.sequences.front().pipelines) {
      json.BeginObject(name);
      FiguresJson(json, f);
      json.EndObject();
    }
    json.EndObject();
  }
  if (!result.sequences.empty()) {
    json.BeginObject("initial_pose_from_recognition")
        .NumberField("rotation_error_deg", result.sequences.front().initial_rotation_error_deg)
        .NumberField("translation_error_mm", result.sequences.front().initial_translation_error_mm)
        .NumberField("aligned_rotation_error_deg",
                     result.sequences.front().aligned_rotation_error_deg)
        .NumberField("aligned_translation_error_mm",
                     result.sequences.front().aligned_translation_error_mm)
        .EndObject();
  }
  int recovery = -1;
  for (const TrackSequenceResult& s : result.sequences) {
    if (s.name.rfind("full_occlusion", 0) == 0) recovery = s.recovery_frames;
  }
  json.IntField("recovery_frames", recovery);
  if (stream != nullptr) StreamJson(json, *stream);
  json.BeginArray("sequences");
  for (const TrackSequenceResult& s : result.sequences) {
    json.BeginObject().StringField("name", s.name).IntField("recovery_frames", s.recovery_frames);
    json.IntField("tracking_while_hidden", s.tracking_while_hidden)
        .NumberField("initial_rotation_error_deg", s.initial_rotation_error_deg)
        .NumberField("initial_translation_error_mm", s.initial_translation_error_mm)
        .NumberField("aligned_rotation_error_deg", s.aligned_rotation_error_deg)
        .NumberField("aligned_translation_error_mm", s.aligned_translation_error_mm)
        .BeginObject("pipelines");
    for (const auto& [name, f] : s.pipelines) {
      json.BeginObject(name);
      FiguresJson(json, f);
      json.EndObject();
    }
    json.EndObject().EndObject();
  }
  json.EndArray().EndObject();
  return json.str();
}

std::string StreamBenchJson(const StreamFigures& stream) {
  JsonWriter json;
  json.BeginObject().StringField("suite", "stream");
  StreamJson(json, stream);
  json.EndObject();
  return json.str();
}

// --- TrackStream end to end -------------------------------------------------------------------

namespace {

double ResidentMb() {
  std::ifstream statm("/proc/self/statm");
  long pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1 << 20);
}

LatencyMs Percentiles(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  const auto at = [&v](double q) {
    return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
  };
  return {at(0.5), at(0.99)};
}

void PoseProto(const vision::SE3& pose, recognition::v1::Pose& out) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.add_rotation(pose.rotation()(r, c));
  }
  for (int i = 0; i < 3; ++i) out.add_translation(pose.translation()(i));
}

struct StreamRun {
  int answers = 0, tracked = 0;
  uint64_t dropped = 0;
  double seconds = 0;
  std::vector<double> latencies_ms;
  std::vector<double> server_latencies_ms;
  std::vector<int> tracked_frames;  // sent frame indices answered TRACKING, ascending
};

// How RunOneStream sends.
struct StreamPlan {
  int frames = 0;
  double fps = 0;  // 0: as fast as the stream accepts them
  std::chrono::microseconds delay{};  // of the first frame after the call
  // When set, it replaces kLossFrames of every kLossPeriod frames (LossFigures).
  const cv::Mat* occluder = nullptr;
  recognition::v1::DetectionMode detection = recognition::v1::DETECTION_MODE_UNSPECIFIED;
};

bool Hidden(const StreamPlan& plan, int k) {
  return plan.occluder != nullptr && k % kLossPeriod >= kLossPeriod - kLossFrames;
}

// One stream sent as `plan` says.
StreamRun RunOneStream(recognition::v1::Recognition::Stub& stub, const Sequence& s,
                       const std::string& object_id, const StreamPlan& plan) {
  const int frames = plan.frames;
  const double fps = plan.fps;
  namespace rv1 = recognition::v1;
  grpc::ClientContext context;
  auto stream = stub.TrackStream(&context);
  std::vector<std::atomic<int64_t>> sent(static_cast<size_t>(frames) + 1);
  const Clock::time_point start = Clock::now() + plan.delay;
  const auto now_us = [&] {
    return std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - start).count();
  };
  std::thread writer([&] {
    const int n = static_cast<int>(s.frames.size());
    for (int k = 0; k < frames; ++k) {
      if (fps > 0) {
        std::this_thread::sleep_until(start + std::chrono::microseconds(
                                                  static_cast<int64_t>(k * 1e6 / fps)));
      }
      rv1::TrackRequest request;
      if (k == 0) {
        request.set_object_id(object_id);
        rv1::CameraIntrinsics& intrinsics = *request.mutable_intrinsics();
        intrinsics.set_fx(s.camera->fx());
        intrinsics.set_fy(s.camera->fy());
        intrinsics.set_cx(s.camera->cx());
        intrinsics.set_cy(s.camera->cy());
        PoseProto(s.gt[0], *request.mutable_initial_pose());
        request.set_detection(plan.detection);
      }
      // Forwards then backwards: 0 1 .. n-1 n-2 .. 1 0 1 ..
      const int period = std::max(1, 2 * n - 2);
      const int phase = k % period;
      const cv::Mat& frame = Hidden(plan, k)
                                 ? *plan.occluder
                                 : s.frames[static_cast<size_t>(phase < n ? phase : period - phase)];
      rv1::RawImage& raw = *request.mutable_frame()->mutable_raw();
      raw.set_format(rv1::PIXEL_FORMAT_GRAY8);
      raw.set_width(static_cast<uint32_t>(frame.cols));
      raw.set_height(static_cast<uint32_t>(frame.rows));
      raw.set_data(frame.data, frame.total());
      request.set_frame_id(static_cast<uint64_t>(k + 1));
      sent[static_cast<size_t>(k + 1)] = now_us();
      if (!stream->Write(request)) break;
    }
    stream->WritesDone();
  });
  StreamRun run;
  rv1::TrackResponse response;
  int64_t last = 0;
  while (stream->Read(&response)) {
    last = now_us();
    ++run.answers;
    if (response.state() == rv1::TRACK_STATE_TRACKING) {
      ++run.tracked;
      run.tracked_frames.push_back(static_cast<int>(response.frame_id()) - 1);
    }
    run.dropped = response.dropped_frames();
    if (response.frame_id() <= static_cast<uint64_t>(frames)) {
      run.latencies_ms.push_back((last - sent[response.frame_id()]) / 1000.0);
      run.server_latencies_ms.push_back(response.latency_ms());
    }
  }
  writer.join();
  (void)stream->Finish();
  run.seconds = last / 1e6;
  return run;
}

// The figures of a stream sent with an occluder.
LossFigures Losses(const StreamPlan& plan, const StreamRun& run) {
  LossFigures f;
  f.latency = Percentiles(run.latencies_ms);
  f.server_latency = Percentiles(run.server_latencies_ms);
  f.answers = run.answers;
  for (int k : run.tracked_frames) f.tracked_while_hidden += Hidden(plan, k);
  double sum = 0;
  int gaps = 0;
  // Reappearances followed by a whole visible stretch.
  for (int back = kLossPeriod; back + kLossPeriod - kLossFrames <= plan.frames;
       back += kLossPeriod) {
    const auto first = std::lower_bound(run.tracked_frames.begin(), run.tracked_frames.end(), back);
    if (first == run.tracked_frames.end() || Hidden(plan, *first) ||
        *first >= back + kLossPeriod) {
      f.recovery_frames_max = -1;  // one never recovered
      f.recovery_frames_mean = -1;
      return f;
    }
    const int frames = *first - back;
    f.recovery_frames_max = std::max(f.recovery_frames_max, frames);
    sum += frames;
    ++gaps;
  }
  f.recovery_frames_mean = gaps > 0 ? sum / gaps : -1;
  return f;
}

}  // namespace

absl::StatusOr<StreamFigures> RunStreamBench(const TrackBenchOptions& options,
                                             int frames_per_stream, std::ostream& progress) {
  namespace rv1 = recognition::v1;
  if (options.datasets.empty()) {
    return absl::InvalidArgumentError("the stream bench needs a dataset");
  }
  absl::StatusOr<Sequence> s =
      FromDataset(options.datasets.front(), options.principal_point_offset_px);
  if (!s.ok()) return s.status();

  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    absl::StrCat("recog-stream-bench-", ::getpid());
  std::filesystem::create_directories(dir);
  absl::StatusOr<std::unique_ptr<store::ModelStore>> store =
      store::OpenSqliteModelStore((dir / "store.db").string());
  if (!store.ok()) return store.status();
  server::ServerOptions server_options;
  server_options.address = "127.0.0.1:0";
  server_options.service.log_rpcs = false;
  absl::StatusOr<std::unique_ptr<server::RecognitionServer>> server =
      server::RecognitionServer::Start(server_options);
  if (!server.ok()) return server.status();
  (*server)->AttachStore(*std::move(store));
  auto channel = grpc::CreateChannel(absl::StrCat("127.0.0.1:", (*server)->port()),
                                     grpc::InsecureChannelCredentials());
  auto stub = rv1::Recognition::NewStub(channel);

  // The face with the CAD model, as a user learns it.
  rv1::LearnObjectRequest learn;
  learn.set_name("tracked");
  rv1::PlanarSource& planar = *learn.mutable_planar();
  planar.set_width_m((s->face_points[1] - s->face_points[0]).norm());
  std::vector<uchar> png;
  cv::imencode(".png", s->face, png);
  planar.mutable_image()->mutable_encoded()->set_data(png.data(), png.size());
  for (int i = 0; i < 4; ++i) {
    rv1::Point2& p = *planar.add_image_points();
    p.set_x(s->face_pixels[i].x);
    p.set_y(s->face_pixels[i].y);
    rv1::Point3& q = *planar.add_cad_points();
    q.set_x(s->face_points[i].x());
    q.set_y(s->face_points[i].y());
    q.set_z(s->face_points[i].z());
  }
  std::ifstream cao(s->cao_path);
  std::stringstream cao_text;
  cao_text << cao.rdbuf();
  planar.mutable_cad_model()->set_format(rv1::MESH_FORMAT_CAO);
  planar.mutable_cad_model()->set_data(cao_text.str());
  rv1::LearnObjectResponse learned;
  {
    grpc::ClientContext context;
    const grpc::Status status = stub->LearnObject(&context, learn, &learned);
    if (!status.ok()) return absl::InternalError(absl::StrCat("learn: ", status.error_message()));
  }

  StreamFigures figures;
  figures.frames_per_stream = frames_per_stream;
  const std::string& id = learned.object().id();
  // Warm-up: the first stream pays for loading the model into the cache.
  (void)RunOneStream(*stub, *s, id, {.frames = 20});
  // Throughput and latency: frames at kPacedFps, a camera faster than the 100 fps asked for, so
  // every processed frame is the next in the sequence and the motion between them stays real.
  const StreamRun one = RunOneStream(*stub, *s, id, {.frames = frames_per_stream, .fps = kPacedFps});
  figures.fps_one_stream = one.seconds > 0 ? one.answers / one.seconds : 0;
  figures.latency = Percentiles(one.latencies_ms);
  figures.server_latency = Percentiles(one.server_latencies_ms);
  figures.tracked_fraction_pct = one.answers > 0 ? 100 * one.tracked / one.answers : 0;
  // Four streams, stream i's frames `stagger` * i after stream 0's: their mean answers a second
  // and pooled latencies.
  struct FourStreams {
    double fps = 0;
    LatencyMs client, server;
  };
  const auto run_four = [&](std::chrono::microseconds stagger) {
    std::vector<StreamRun> four(4);
    std::vector<std::thread> threads;
    for (int i = 0; i < 4; ++i) {
      threads.emplace_back([&, i] {
        four[i] = RunOneStream(
            *stub, *s, id,
            {.frames = frames_per_stream, .fps = kPacedFps / 4, .delay = stagger * i});
      });
    }
    for (std::thread& t : threads) t.join();
    std::vector<double> client, server;
    FourStreams out;
    for (const StreamRun& r : four) {
      out.fps += (r.seconds > 0 ? r.answers / r.seconds : 0) / 4;
      client.insert(client.end(), r.latencies_ms.begin(), r.latencies_ms.end());
      server.insert(server.end(), r.server_latencies_ms.begin(), r.server_latencies_ms.end());
    }
    out.client = Percentiles(std::move(client));
    out.server = Percentiles(std::move(server));
    return out;
  };
  const FourStreams in_step = run_four(std::chrono::microseconds(0));
  const FourStreams staggered =
      run_four(std::chrono::microseconds(static_cast<int64_t>(1e6 / kPacedFps)));
  figures.fps_per_stream_4 = in_step.fps;
  figures.latency_4 = in_step.client;
  figures.server_latency_4 = in_step.server;
  figures.latency_4_staggered = staggered.client;
  figures.server_latency_4_staggered = staggered.server;
  // Overload: frames flooded as fast as the stream takes them. Two floods, the second twice as
  // long: memory that stays flat grows by no more the second time than the first.
  const double rss_before = ResidentMb();
  const StreamRun flood = RunOneStream(*stub, *s, id, {.frames = frames_per_stream});
  const double rss_after_first = ResidentMb();
  const StreamRun longer = RunOneStream(*stub, *s, id, {.frames = 2 * frames_per_stream});
  figures.dropped_frames = flood.dropped + longer.dropped;
  figures.flood_answers = flood.answers + longer.answers;
  figures.flood_tracked = flood.tracked + longer.tracked;
  figures.rss_growth_mb = ResidentMb() - rss_after_first;
  figures.rss_growth_first_flood_mb = rss_after_first - rss_before;
  figures.flood_server_latency = Percentiles(flood.server_latencies_ms);
  const StreamRun flood_in_frame = RunOneStream(
      *stub, *s, id, {.frames = frames_per_stream, .detection = rv1::DETECTION_MODE_IN_FRAME});
  figures.flood_in_frame_answers = flood_in_frame.answers;
  figures.flood_in_frame_tracked = flood_in_frame.tracked;
  figures.flood_in_frame_server_latency = Percentiles(flood_in_frame.server_latencies_ms);
  // Losses: a busy texture (seeded noise, lightly blurred: something close to the lens) fills the
  // frame now and then, so each detection while it is there costs a full search.
  cv::Mat occluder(s->frames.front().size(), CV_8UC1);
  cv::RNG rng(7);
  rng.fill(occluder, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(occluder, occluder, cv::Size(5, 5), 1.5);
  for (const bool background : {false, true}) {
    const StreamPlan plan{.frames = frames_per_stream,
                          .fps = kPacedFps,
                          .occluder = &occluder,
                          .detection = background ? rv1::DETECTION_MODE_BESIDE_TRACKING
                                                  : rv1::DETECTION_MODE_IN_FRAME};
    (background ? figures.losses_background : figures.losses_inline) =
        Losses(plan, RunOneStream(*stub, *s, id, plan));
  }
  progress << absl::StrFormat(
      "stream, frames sent at %.0f fps: 1 stream %.0f fps (p50 %.2f ms, p99 %.2f ms, %d %% "
      "tracking); 4 streams at %.0f fps each: %.0f fps each (p50 %.2f ms, p99 %.2f ms; "
      "staggered: p50 %.2f ms, p99 %.2f ms)\n"
      "server side: 1 stream p50 %.2f ms, p99 %.2f ms; 4 streams p50 %.2f ms, p99 %.2f ms; "
      "staggered p50 %.2f ms, p99 %.2f ms\n"
      "flooded: %d answers (%d tracking), %u frames dropped (first flood: server p50 %.2f ms, "
      "p99 %.2f ms); "
      "resident memory %+.1f MB over the first flood, "
      "%+.1f MB over the second (twice as long)\n",
      kPacedFps, figures.fps_one_stream, figures.latency.p50, figures.latency.p99,
      figures.tracked_fraction_pct, kPacedFps / 4, figures.fps_per_stream_4,
      figures.latency_4.p50, figures.latency_4.p99, figures.latency_4_staggered.p50,
      figures.latency_4_staggered.p99, figures.server_latency.p50, figures.server_latency.p99,
      figures.server_latency_4.p50, figures.server_latency_4.p99,
      figures.server_latency_4_staggered.p50, figures.server_latency_4_staggered.p99,
      figures.flood_answers, figures.flood_tracked, figures.dropped_frames,
      figures.flood_server_latency.p50,
      figures.flood_server_latency.p99, figures.rss_growth_first_flood_mb, figures.rss_growth_mb);
  progress << absl::StrFormat(
      "flooded, detections in the frame's turn: %d answers, %d tracking, server p50 %.2f ms, "
      "p99 %.2f ms\n",
      figures.flood_in_frame_answers, figures.flood_in_frame_tracked,
      figures.flood_in_frame_server_latency.p50, figures.flood_in_frame_server_latency.p99);
  for (const bool background : {false, true}) {
    const LossFigures& f = background ? figures.losses_background : figures.losses_inline;
    progress << absl::StrFormat(
        "losses, detections %s: p50 %.2f ms, p99 %.2f ms (server %.2f / %.2f ms), %d answers, "
        "back %.1f frames after reappearing (max %d), %d hidden frames reported tracking\n",
        background ? "beside the tracking" : "in the frame's turn", f.latency.p50,
        f.latency.p99, f.server_latency.p50, f.server_latency.p99, f.answers,
        f.recovery_frames_mean, f.recovery_frames_max, f.tracked_while_hidden);
  }
  (*server)->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
  std::error_code ignored;
  std::filesystem::remove_all(dir, ignored);
  return figures;
}

}  // namespace bench
