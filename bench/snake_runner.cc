#include "bench/snake_runner.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "bench/json_writer.h"
#include "bench/snake_scenes.h"
#include "vision/contour/snake.h"

namespace bench {

namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// Runs a fresh tracker over `frames`, `repeats` times; the steps of the last run and the mean
// tracker time a frame.
absl::StatusOr<std::pair<std::vector<vision::ContourStep>, double>> Track(
    const std::vector<cv::Mat>& frames, const vision::ContourTrackerOptions& options,
    int repeats) {
  std::vector<vision::ContourStep> steps;
  Clock::duration total{};
  for (int r = 0; r < repeats; ++r) {
    vision::ContourTracker tracker(options);
    steps.clear();
    for (const cv::Mat& frame : frames) {
      const Clock::time_point start = Clock::now();
      absl::StatusOr<vision::ContourStep> step = tracker.Step(frame);
      total += Clock::now() - start;
      if (!step.ok()) return step.status();
      steps.push_back(*std::move(step));
    }
  }
  return std::make_pair(std::move(steps), Ms(total) / (repeats * frames.size()));
}

void CountStates(const std::vector<vision::ContourStep>& steps, int& acquisitions, int& losses) {
  acquisitions = losses = 0;
  vision::ContourState last = vision::ContourState::kSearching;
  for (const vision::ContourStep& s : steps) {
    acquisitions += s.state == vision::ContourState::kTracking && last != s.state;
    losses += s.state == vision::ContourState::kLost && last == vision::ContourState::kTracking;
    last = s.state;
  }
}

absl::StatusOr<SnakeSyntheticFigures> RunSynthetic(const SnakeSequence& sequence,
                                                   const std::vector<cv::Mat>& small,
                                                   const vision::ContourTrackerOptions& options,
                                                   int repeats) {
  SnakeSyntheticFigures f;
  absl::StatusOr<std::pair<std::vector<vision::ContourStep>, double>> full =
      Track(sequence.frames, options, repeats);
  if (!full.ok()) return full.status();
  absl::StatusOr<std::pair<std::vector<vision::ContourStep>, double>> fast =
      Track(small, options, repeats);
  if (!fast.ok()) return fast.status();
  f.frames = static_cast<int>(sequence.frames.size());
  f.ms_per_frame = full->second;
  f.ms_per_frame_128 = fast->second;
  double sum = 0, tracked_sum = 0, iterations = 0;
  for (int i = 0; i < f.frames; ++i) {
    const vision::ContourStep& s = full->first[i];
    const bool tracking = s.state == vision::ContourState::kTracking;
    const double iou =
        tracking ? MaskIou(PolygonMask(s.contour, sequence.masks[i].size()), sequence.masks[i])
                 : 0;
    f.iou.push_back(iou);
    if (i > 0) sum += iou;
    f.tracked += tracking;
    tracked_sum += iou;
    iterations += s.snake_iterations;
  }
  f.iou_mean = f.frames > 1 ? sum / (f.frames - 1) : 0;
  f.iou_tracked_mean = f.tracked > 0 ? tracked_sum / f.tracked : 0;
  f.mean_snake_iterations = iterations / f.frames;
  CountStates(full->first, f.acquisitions, f.losses);
  return f;
}

absl::StatusOr<std::vector<cv::Mat>> ReadGray(const std::string& path, int max_frames) {
  cv::VideoCapture capture(path);
  if (!capture.isOpened()) return absl::DataLossError(absl::StrCat("cannot decode ", path));
  std::vector<cv::Mat> frames;
  cv::Mat frame;
  while (static_cast<int>(frames.size()) < max_frames && capture.read(frame)) {
    cv::Mat gray;
    if (frame.channels() == 1) {
      gray = frame.clone();
    } else {
      cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    }
    frames.push_back(gray);
  }
  if (frames.size() < 2) return absl::DataLossError(absl::StrCat(path, ": fewer than 2 frames"));
  return frames;
}

// Four tracked frames, evenly spread over the tracked ones, side by side at 320 px wide, the
// contour in green and its box in yellow.
cv::Mat Strip(const std::vector<cv::Mat>& frames, const std::vector<vision::ContourStep>& steps) {
  std::vector<int> tracked;
  for (size_t i = 0; i < steps.size(); ++i) {
    if (steps[i].state == vision::ContourState::kTracking) tracked.push_back(static_cast<int>(i));
  }
  if (tracked.empty()) return {};
  std::vector<cv::Mat> tiles;
  for (int k = 0; k < 4; ++k) {
    const int i = tracked[(tracked.size() - 1) * (2 * k + 1) / 8];
    cv::Mat color;
    cv::cvtColor(frames[i], color, cv::COLOR_GRAY2BGR);
    std::vector<cv::Point> polygon;
    for (const cv::Point2d& p : steps[i].contour) polygon.emplace_back(cvRound(p.x), cvRound(p.y));
    cv::rectangle(color, steps[i].region, cv::Scalar(0, 220, 255), 1);
    cv::polylines(color, polygon, true, cv::Scalar(0, 255, 0), 2, cv::LINE_AA);
    cv::putText(color, absl::StrCat("frame ", i), cv::Point(8, 24), cv::FONT_HERSHEY_SIMPLEX, 0.7,
                cv::Scalar(255, 255, 255), 2);
    const double scale = 320.0 / color.cols;
    cv::resize(color, color, cv::Size(), scale, scale, cv::INTER_AREA);
    tiles.push_back(color);
  }
  cv::Mat strip;
  cv::hconcat(tiles, strip);
  return strip;
}

}  // namespace

absl::StatusOr<SnakeBenchResult> RunSnakeBench(const SnakeBenchOptions& options,
                                               std::ostream& progress) {
  SnakeBenchResult result;
  result.seed = options.seed;
  SnakeSceneOptions scene;
  scene.seed = options.seed;
  absl::StatusOr<SnakeSequence> sequence = RenderSnakeSequence(scene);
  if (!sequence.ok()) return sequence.status();
  std::vector<cv::Mat> small;
  for (const cv::Mat& f : sequence->frames) small.push_back(vision::ResampleToWorking(f, 128));
  const int repeats = options.quick ? 1 : 10;
  progress << absl::StrFormat(
      "synthetic blob, seed %d (defaults tuned on seed %d): %d frames %dx%d, %d timing runs\n",
      options.seed, kSnakeTuningSeed, scene.frames, scene.width, scene.height, repeats);
  for (const auto& [name, method] : {std::pair{"greedy", vision::SnakeMethod::kGreedy},
                                     std::pair{"kass", vision::SnakeMethod::kKass}}) {
    vision::ContourTrackerOptions tracker;
    tracker.snake.method = method;
    if (method == vision::SnakeMethod::kKass) {
      // Its own weights, tuned like greedy's on the tuning seed: elasticity already contracts a
      // Kass snake, so it needs less balloon and less continuity.
      tracker.snake.continuity = 0.1;
      tracker.snake.balloon = 0.1;
    }
    absl::StatusOr<SnakeSyntheticFigures> f = RunSynthetic(*sequence, small, tracker, repeats);
    if (!f.ok()) return f.status();
    progress << absl::StrFormat("  %-6s IoU %.3f, %.4f ms/frame at 128x128, %.4f at 640x480\n",
                                name, f->iou_mean, f->ms_per_frame_128, f->ms_per_frame);
    result.synthetic[name] = *std::move(f);
  }

  std::vector<cv::Mat> rows;
  for (const std::string& path : options.videos) {
    if (!std::filesystem::exists(path)) {
      progress << "  skipped " << path << ": not found\n";
      result.skipped.push_back(path);
      continue;
    }
    absl::StatusOr<std::vector<cv::Mat>> frames = ReadGray(path, options.quick ? 100 : 300);
    if (!frames.ok()) return frames.status();
    absl::StatusOr<std::pair<std::vector<vision::ContourStep>, double>> run =
        Track(*frames, {}, options.quick ? 1 : 3);
    if (!run.ok()) return run.status();
    SnakeVideoFigures v;
    v.name = std::filesystem::path(path).filename().string();
    v.frames = static_cast<int>(frames->size());
    v.width = frames->front().cols;
    v.height = frames->front().rows;
    v.ms_per_frame = run->second;
    int attention_frames = 0;
    for (const vision::ContourStep& s : run->first) {
      v.searching += s.state == vision::ContourState::kSearching;
      v.lost += s.state == vision::ContourState::kLost;
      if (s.state == vision::ContourState::kTracking) {
        ++v.tracking;
        v.mean_contour_points += s.contour.size();
        v.mean_box_fraction += s.region.area() / static_cast<double>(v.width * v.height);
      }
    }
    // Regions per attention run, from a separate pass over consecutive frames (the tracker does
    // not report them).
    for (size_t i = 1; i < frames->size(); ++i) {
      absl::StatusOr<vision::AttentionResult> a =
          vision::FindMovingRegion((*frames)[i - 1], (*frames)[i]);
      if (!a.ok()) return a.status();
      v.mean_regions += a->regions;
      ++attention_frames;
    }
    v.mean_regions /= std::max(1, attention_frames);
    if (v.tracking > 0) {
      v.mean_contour_points /= v.tracking;
      v.mean_box_fraction /= v.tracking;
    }
    int losses = 0;
    CountStates(run->first, v.acquisitions, losses);
    progress << absl::StrFormat("  %s: %d frames %dx%d, %.3f ms/frame, tracking %d frames\n",
                                v.name, v.frames, v.width, v.height, v.ms_per_frame, v.tracking);
    if (!options.picture.empty()) {
      cv::Mat strip = Strip(*frames, run->first);
      if (!strip.empty()) rows.push_back(strip);
    }
    result.videos.push_back(std::move(v));
  }
  if (!options.picture.empty() && !rows.empty()) {
    int width = 0;
    for (const cv::Mat& r : rows) width = std::max(width, r.cols);
    for (cv::Mat& r : rows) {
      cv::copyMakeBorder(r, r, 0, 0, 0, width - r.cols, cv::BORDER_CONSTANT, cv::Scalar::all(0));
    }
    cv::Mat picture;
    cv::vconcat(rows, picture);
    if (!cv::imwrite(options.picture, picture)) {
      return absl::UnavailableError(absl::StrCat("cannot write ", options.picture));
    }
    result.picture = options.picture;
  }
  return result;
}

void PrintSnakeTable(const SnakeBenchResult& result, std::ostream& out) {
  out << absl::StrFormat("\nsynthetic blob, seed %d (tuned on seed %d)\n", result.seed,
                         kSnakeTuningSeed);
  out << absl::StrFormat("%-8s %8s %11s %8s %6s %6s %12s %12s %8s %6s\n", "snake", "IoU",
                         "IoU_tracked", "tracked", "acq", "lost", "ms_128x128", "fps_128x128",
                         "ms_640", "iters");
  for (const auto& [name, f] : result.synthetic) {
    out << absl::StrFormat("%-8s %8.3f %11.3f %5d/%-2d %6d %6d %12.4f %12.0f %8.4f %6.1f\n", name,
                           f.iou_mean, f.iou_tracked_mean, f.tracked, f.frames, f.acquisitions,
                           f.losses, f.ms_per_frame_128,
                           f.ms_per_frame_128 > 0 ? 1000 / f.ms_per_frame_128 : 0, f.ms_per_frame,
                           f.mean_snake_iterations);
  }
  if (!result.videos.empty()) {
    out << absl::StrFormat("\n%-14s %7s %9s %9s %9s %9s %5s %4s %8s %7s %7s\n", "video", "frames",
                           "size", "ms/frame", "searching", "tracking", "lost", "acq", "regions",
                           "points", "box");
  }
  for (const SnakeVideoFigures& v : result.videos) {
    out << absl::StrFormat("%-14s %7d %9s %9.3f %9d %9d %5d %4d %8.2f %7.1f %6.1f%%\n", v.name,
                           v.frames, absl::StrCat(v.width, "x", v.height), v.ms_per_frame,
                           v.searching, v.tracking, v.lost, v.acquisitions, v.mean_regions,
                           v.mean_contour_points, 100 * v.mean_box_fraction);
  }
  for (const std::string& s : result.skipped) out << "skipped (not found): " << s << "\n";
  if (!result.picture.empty()) out << "picture: " << result.picture << "\n";
}

std::string SnakeJson(const SnakeBenchResult& result, const std::string& command) {
  JsonWriter json;
  json.BeginObject();
  json.StringField("suite", "snake");
  const auto def = result.synthetic.find("greedy");
  const bool have = def != result.synthetic.end();
  json.NumberField("iou_mean", have ? def->second.iou_mean : 0);
  json.NumberField("ms_per_frame", have ? def->second.ms_per_frame_128 : 0);
  json.StringField("command", command);
  json.IntField("seed", result.seed);
  json.IntField("tuning_seed", kSnakeTuningSeed);
  json.StringField("default_snake", "greedy");
  json.BeginObject("synthetic");
  for (const auto& [name, f] : result.synthetic) {
    json.BeginObject(name);
    json.IntField("frames", f.frames);
    json.NumberField("iou_mean", f.iou_mean);
    json.NumberField("iou_tracked_mean", f.iou_tracked_mean);
    json.IntField("tracked", f.tracked);
    json.IntField("acquisitions", f.acquisitions);
    json.IntField("losses", f.losses);
    json.NumberField("ms_per_frame_128", f.ms_per_frame_128);
    json.NumberField("fps_128", f.ms_per_frame_128 > 0 ? 1000 / f.ms_per_frame_128 : 0);
    json.NumberField("ms_per_frame_640x480", f.ms_per_frame);
    json.NumberField("mean_snake_iterations", f.mean_snake_iterations);
    json.BeginArray("iou_per_frame");
    for (double v : f.iou) json.Number(v);
    json.EndArray();
    json.EndObject();
  }
  json.EndObject();
  json.BeginArray("videos");
  for (const SnakeVideoFigures& v : result.videos) {
    json.BeginObject();
    json.StringField("name", v.name);
    json.IntField("frames", v.frames);
    json.IntField("width", v.width);
    json.IntField("height", v.height);
    json.NumberField("ms_per_frame", v.ms_per_frame);
    json.IntField("searching", v.searching);
    json.IntField("tracking", v.tracking);
    json.IntField("lost", v.lost);
    json.IntField("acquisitions", v.acquisitions);
    json.NumberField("mean_regions", v.mean_regions);
    json.NumberField("mean_contour_points", v.mean_contour_points);
    json.NumberField("mean_box_fraction", v.mean_box_fraction);
    json.EndObject();
  }
  json.EndArray();
  json.BeginArray("skipped");
  for (const std::string& s : result.skipped) json.String(s);
  json.EndArray();
  if (!result.picture.empty()) json.StringField("picture", result.picture);
  json.EndObject();
  return json.str();
}

}  // namespace bench
