// recog-bench: evaluation suites of the recognition service. `recog-bench planar --help` for usage.
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/strings/str_cat.h"
#include "bench/em_runner.h"
#include "bench/handeye_runner.h"
#include "bench/planar_report.h"
#include "bench/planar_runner.h"
#include "bench/ppf_runner.h"
#include "bench/repeatability.h"
#include "bench/snake_runner.h"
#include "bench/track_runner.h"
#include "server/heap.h"

namespace {

constexpr std::string_view kUsage =
    "usage: recog-bench planar [--json FILE] [--dataset DIR]... [--suite NAME]...\n"
    "                          [--shared-data DIR] [--opencv-data DIR] [--quick] [--ablation]\n"
    "       recog-bench repeatability [--json FILE] [--opencv-data DIR] [--quick]\n"
    "       recog-bench ppf [--json FILE] [--shared-data DIR] [--surface-data DIR]\n"
    "                       [--quick] [--tuning] [--sweep] [--pipeline ours|opencv]...\n"
    "                       [--absent-scenes N]\n"
    "       recog-bench ppf --model F --scene F --gt F [--units mm|m] [--json FILE]\n"
    "       recog-bench track [--json FILE] [--dataset DIR]... [--shared-data DIR] [--quick]\n"
    "                         [--no-synthetic] [--no-stream] [--principal-point-offset PX]\n"
    "                         [--frame-step N] [--extra-levels-after-drop N]\n"
    "                         [--seed N]\n"
    "       recog-bench stream [--json FILE] [--dataset DIR] [--shared-data DIR] [--quick]\n"
    "                          [--principal-point-offset PX]\n"
    "       recog-bench handeye [--json FILE] [--shared-data DIR] [--trials N]\n"
    "       recog-bench snake [--json FILE] [--quick] [--shared-data DIR] [--picture FILE]\n"
    "                         [--seed N]\n"
    "       recog-bench em [--json FILE] [--quick] [--seed N]\n"
    "\n"
    "handeye: our hand-eye calibration (vision::CalibrateHandEye: Tsai-Lenz, Park-Martin,\n"
    "Daniilidis) and OpenCV's calibrateHandEye (TSAI, PARK, HORAUD, ANDREFF, DANIILIDIS) on the\n"
    "same stations: calib/handeye_synthetic_gt (exact), the Franka eye-in-hand set (targets by\n"
    "our chessboard finder, 9x6 x 23.6 mm) against ViSP's published eMc, the eye-to-hand set\n"
    "(AprilTag 36h11, 48 mm; distance from the methods' medoid), the time for 24 stations\n"
    "(median of 201 calls), and seeded noisy rigs: error against noise (12 stations) and\n"
    "against the number of stations (0.2 deg, 1 mm).\n"
    "  --trials N          rigs a curve point (default 20)\n"
    "\n"
    "snake: the attention module and contour tracker of Denzler et al. section 4\n"
    "(vision::ContourTracker, default options: 128x128, greedy snake; and the Kass snake)\n"
    "on a synthetic moving blob (640x480, exact masks: contour IoU per frame, ms per frame\n"
    "at 640x480 and at 128x128, one thread), then speed and what is tracked on\n"
    "tracking/motion/video.avi and opencv-doc vtest.avi (no ground truth; skipped if absent).\n"
    "  --picture FILE      a PNG strip of 4 tracked frames per video, the contour drawn\n"
    "  --quick             one timing run, the first 100 frames of each video\n"
    "  --seed N            of the synthetic sequence (default 1; the defaults were tuned on 2)\n"
    "\n"
    "em: Denzler et al.'s statistical 3D models (vision/views/, default options) on synthetic\n"
    "objects of 3D point features in a 0.2 m cube, 640x480 renders (f 500, 0.6 m, 1 px\n"
    "position noise, 50 % background points): detector localisation; 3D feature error of\n"
    "15-feature objects learned from 40 views (detected and exact points) and against the\n"
    "number of views (5-50, exact points); classification and pose among 5 objects (15-30\n"
    "features) on images of each and of background only, the decision threshold tuned on\n"
    "seeds 1000 + N, reported on seeds N; one thread.\n"
    "  --quick             2 objects a learning figure, 3 test images per object\n"
    "  --seed N            test seed (default 1)\n"
    "\n"
    "track: our edge tracker (vision::TrackSession, default options) from the first frame's\n"
    "ground truth (ours) and from our recogniser's pose (ours_from_recognition: the face\n"
    "largest in frame 1, rectified from it by the ground truth, learned with the CAD model),\n"
    "and OpenCV contrib's rapid (Rapid, 100 lines, radius 20, OpenCV's test settings) from\n"
    "the ground truth, one thread each, on every --dataset (default\n"
    "tracking/teabox_blender) and on rendered box sequences (smooth, fast_motion,\n"
    "motion_blur, illumination, partial_occlusion, full_occlusion); then TrackStream end to\n"
    "end, what `stream` runs alone: a loopback server over a temp store, the face learned with\n"
    "its CAD model, the sequence sent forwards and backwards from frame 1's ground truth; one\n"
    "stream at 240 fps, 4 at 60 fps each (in step, then staggered), floods (frames as fast as\n"
    "the stream takes them; memory over a flood and one twice as long), and one stream with a\n"
    "busy texture over the frame now and then, its detections in the frame's turn and beside\n"
    "the tracking (the default).\n"
    "  --dataset DIR       a teabox-layout folder (repeatable)\n"
    "  --principal-point-offset PX  added to the datasets' cx, cy (default -0.5: Blender\n"
    "                      writes the image centre in pixel-corner coordinates)\n"
    "  --quick             40 rendered frames a condition, 200 streamed frames\n"
    "  --no-synthetic / --no-stream  skip those parts\n"
    "  --seed N            of the rendered sequences (default 1, the test seed; 2-5 tune)\n"
    "  --frame-step N      every Nth frame to the trackers, those between dropped (a stream\n"
    "                      behind its camera; ours is told how many, rapid is not)\n"
    "  --extra-levels-after-drop N  ours' TrackSessionOptions field of that name\n"
    "stream takes --dataset (its first), --principal-point-offset and --quick as track does.\n"
    "\n"
    "ppf: our shape recogniser (RecognizeShape, default options) and OpenCV's\n"
    "PPF3DDetector(0.05, 0.05) + match(1/40, 0.05) + ICP(100, 0.005, 2.5, 8) on its top 2\n"
    "(its ppf_load_match sample, trained at 0.05 instead of the sample's 0.025 for time),\n"
    "one thread each, on: synthetic Primitives and Household depth scenes (640x480, f 525;\n"
    "1 and 2 instances, distractors, table or bin; noise 1.5 / 0.7 % of the diameter),\n"
    "Mian rs1, the Stanford Retrieval scenes and object-absent real scenes. Pose correct:\n"
    "t < diameter / 10 and R < 12 deg, symmetry-aware; see bench/ppf_eval.h. OpenCV is not\n"
    "decisive: any pose it returns counts, so its false-positive rate is by construction.\n"
    "Scene normals: ours estimates its own; OpenCV gets computeNormalsPC3d (6 neighbours,\n"
    "flipped toward the sensor); Mian's file normals go to both.\n"
    "  --json FILE         also write the figures as JSON\n"
    "  --shared-data DIR   holds 3d/ (default $RECOG_SHARED_DATA, else ../shared/data)\n"
    "  --surface-data DIR  opencv-doc surface_matching/data (the full rs1_normals.ply)\n"
    "  --quick             2 objects a synthetic set, 3 scenes each; Mian parasaurolophus on\n"
    "                      the 12k rs1; one Stanford scene\n"
    "  --tuning            the synthetic tuning seeds (0-24) instead of the test seeds (1000-)\n"
    "  --absent-scenes N   scenes without the target per object (default 5, at most 30)\n"
    "  --sweep             also both pipelines over ddist x scene sampling (tuning scenes and\n"
    "                      the 12k rs1), recall vs ms, in the JSON under \"sweep\"\n"
    "  --pipeline NAME     run only this pipeline (repeatable; default both); also\n"
    "                      ours-with-planes: ours with background planes kept as evidence;\n"
    "                      ours-by-votes: ours refining the most voted clusters, no rough fit;\n"
    "                      ours-without-close-occlusion: ours without the close-occlusion\n"
    "                      term of the presence margin;\n"
    "                      ours-catalogue: ours searching the set's whole catalogue in every\n"
    "                      scene, as the service's Recognize does (the target's detections that\n"
    "                      another object explains are dropped);\n"
    "                      opencv-sample: the peer trained at 0.025 as its sample does;\n"
    "                      pcl: PCL's PPFRegistration as its ppf_object_recognition app\n"
    "                      runs it (one pose, not decisive)\n"
    "  --model/--scene/--gt  one Mian-format case (PLY with normals, .xf p_scene = T p_model)\n"
    "  --units mm|m        of those files (default mm)\n"
    "\n"
    "repeatability: how many of our corners and of SIFT's keypoints in each synthetic model\n"
    "image are found again where the exact homography puts them, per condition (scale,\n"
    "rotation, illumination, tilt): ours, ours with the input-doubled octave, SIFT, and SIFT\n"
    "without its doubled octave's points; see bench/repeatability.h.\n"
    "\n"
    "planar:\n"
    "Runs our planar recogniser (default options), the paper's pipeline (PaperOptions)\n"
    "and two SIFT peers on the same images, one thread each, and prints recognition rate,\n"
    "false-positive rate, mean corner error and ms per image per condition and overall.\n"
    "Both peers: OpenCV SIFT, FLANN KD-tree (4 trees, 32 checks), RANSAC 3 px per model,\n"
    "present iff >= 10 inliers.\n"
    "  sift            find_object's defaults: one index over the whole catalogue, queried\n"
    "                  by the scene; ratio 0.8 on squared distances; each match goes to the\n"
    "                  model of its nearest neighbour. Ratios are taken against this peer.\n"
    "  sift_per_model  the scene indexed, each model queried against it, ratio 0.75\n"
    "                  (OpenCV's feature_homography tutorial).\n"
    "\n"
    "  --json FILE         also write the figures as JSON\n"
    "  --dataset DIR       run only this Oxford-layout folder (img1.*..imgN.*, H1toNp; 10 px);\n"
    "                      repeatable\n"
    "  --suite NAME        run only this suite (box, oxford_boat, iguazu_noise, synthetic, graf,\n"
    "                      low_texture, lookalikes, catalogue_20, ...); repeatable\n"
    "  --shared-data DIR   holds 2d/box, 2d/oxford_boat, 2d/iguazu_noise\n"
    "                      (default $RECOG_SHARED_DATA, else ../shared/data)\n"
    "  --opencv-data DIR   opencv-doc sample pictures (and graf1/graf3/H1to3p.xml) for the\n"
    "                      synthetic, graf, low_texture and lookalikes suites\n"
    "                      (default: opencv-doc examples/data, as found at build time)\n"
    "  --quick             a reduced set of every suite (box, synthetic, graf, low_texture,\n"
    "                      lookalikes; no Oxford folders) for a smoke test\n"
    "  --ablation          also ours with LMedS, with MAGSAC, with Zernike magnitudes, learned\n"
    "                      without the tilted views, without the over-exposed views, with\n"
    "                      blobs, with every image also searched doubled (octave -1), and the\n"
    "                      paper with our ratio test\n";

int Usage(std::string_view error) {
  std::cerr << "recog-bench: " << error << "\n" << kUsage;
  return 2;
}

// Writes a suite's JSON; the exit status: 0, or 1 (with a message) if the file cannot be written.
int WriteJson(const std::string& path, const std::string& json) {
  std::ofstream out(path);
  out << json;
  if (!out) {
    std::cerr << "recog-bench: cannot write " << path << "\n";
    return 1;
  }
  return 0;
}

// Prints a suite's table and writes its JSON if a path is given; the exit status: 0, or 1 with a
// message when the suite or the file fails.
template <typename Result, typename Print, typename Json>
int Report(const absl::StatusOr<Result>& result, Print print, const std::string& json_path,
           Json json) {
  if (!result.ok()) {
    std::cerr << "recog-bench: " << result.status() << "\n";
    return 1;
  }
  print(*result, std::cout);
  if (json_path.empty()) return 0;
  return WriteJson(json_path, json(*result));
}

// `v` as a whole number from `min` to `max`; nullopt for anything else.
std::optional<int> ParseCount(std::string_view v, int min,
                              int max = std::numeric_limits<int>::max()) {
  int n = 0;
  const auto [end, error] = std::from_chars(v.data(), v.data() + v.size(), n);
  if (error != std::errc() || end != v.data() + v.size() || n < min || n > max) return std::nullopt;
  return n;
}

std::filesystem::path DefaultSharedData() {
  if (const char* env = std::getenv("RECOG_SHARED_DATA"); env != nullptr && *env != '\0')
    return env;
  return "../shared/data";
}

int RunPlanar(const std::vector<std::string_view>& args, const std::string& command) {
  bench::PlanarBenchOptions options;
  options.shared_data = DefaultSharedData();
  options.opencv_data = RECOG_OPENCV_DOC_DATA_DIR;
  std::string json_path;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string_view a = args[i];
    auto value = [&]() -> const std::string_view* {
      return i + 1 < args.size() ? &args[++i] : nullptr;
    };
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--quick") {
      options.quick = true;
    } else if (a == "--ablation") {
      options.ablation = true;
    } else if (a == "--json" || a == "--dataset" || a == "--suite" || a == "--shared-data" ||
               a == "--opencv-data") {
      const std::string_view* v = value();
      if (v == nullptr) return Usage(std::string(a) + " needs a value");
      if (a == "--json") json_path = *v;
      if (a == "--dataset") options.datasets.emplace_back(*v);
      if (a == "--suite") options.suites.emplace_back(*v);
      if (a == "--shared-data") options.shared_data = *v;
      if (a == "--opencv-data") options.opencv_data = *v;
    } else {
      return Usage("unknown argument " + std::string(a));
    }
  }

  return Report(bench::RunPlanarBench(options, std::cerr, isatty(STDERR_FILENO) != 0),
                bench::PrintPlanarTable, json_path, [&](const bench::PlanarBenchResult& r) {
                  return bench::PlanarJson(r, {command, options.quick});
                });
}

int RunPpf(const std::vector<std::string_view>& args, const std::string& command) {
  bench::PpfBenchOptions options;
  options.shared_data = DefaultSharedData();
  options.opencv_surface_data = RECOG_SURFACE_MATCHING_DATA_DIR;
  std::string json_path;
  std::vector<std::string> pipelines;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string_view a = args[i];
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--quick") {
      options.quick = true;
    } else if (a == "--tuning") {
      options.tuning = true;
    } else if (a == "--sweep") {
      options.sweep = true;
    } else if (a == "--json" || a == "--shared-data" || a == "--surface-data" || a == "--model" ||
               a == "--scene" || a == "--gt" || a == "--units" || a == "--pipeline" ||
               a == "--absent-scenes") {
      if (i + 1 >= args.size()) return Usage(std::string(a) + " needs a value");
      const std::string_view v = args[++i];
      if (a == "--json") json_path = v;
      if (a == "--shared-data") options.shared_data = v;
      if (a == "--surface-data") options.opencv_surface_data = v;
      if (a == "--model") options.model = v;
      if (a == "--scene") options.scene = v;
      if (a == "--gt") options.gt = v;
      if (a == "--pipeline") {
        if (std::find(std::begin(bench::kPpfPipelineNames), std::end(bench::kPpfPipelineNames),
                      v) == std::end(bench::kPpfPipelineNames)) {
          std::string names;
          for (std::string_view n : bench::kPpfPipelineNames) {
            names += (names.empty() ? "" : ", ") + std::string(n);
          }
          return Usage("--pipeline is one of " + names);
        }
        pipelines.emplace_back(v);
      }
      if (a == "--absent-scenes") {
        const std::optional<int> n = ParseCount(v, 0, bench::kMaxAbsentScenes);
        if (!n) return Usage("--absent-scenes is 0 to " + std::to_string(bench::kMaxAbsentScenes));
        options.absent_scenes = *n;
      }
      if (a == "--units") {
        if (v != "mm" && v != "m") return Usage("--units is mm or m");
        options.metres_per_unit = v == "mm" ? 0.001 : 1.0;
      }
    } else {
      return Usage("unknown argument " + std::string(a));
    }
  }
  if (!pipelines.empty()) options.pipelines = pipelines;
  const int given = !options.model.empty() + !options.scene.empty() + !options.gt.empty();
  if (given != 0 && given != 3) return Usage("--model, --scene and --gt go together");

  return Report(bench::RunPpfBench(options, std::cerr), bench::PrintPpfTable, json_path,
                [&](const bench::PpfBenchResult& r) {
                  return bench::PpfJson(r, command, options.quick);
                });
}

// `track`, or with stream_only `stream`: the tracking suites, then TrackStream end to end; or
// TrackStream alone.
int RunTrack(const std::vector<std::string_view>& args, bool stream_only) {
  bench::TrackBenchOptions options;
  std::string json_path;
  std::string shared = DefaultSharedData();
  bool stream = true;
  const auto tracking_only = [](std::string_view a) {
    return a == "--no-synthetic" || a == "--no-stream" || a == "--seed" || a == "--frame-step" ||
           a == "--extra-levels-after-drop";
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string_view a = args[i];
    if (stream_only && tracking_only(a)) {
      return Usage(std::string(a) + " belongs to track, not to stream");
    }
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--quick") {
      options.quick = true;
    } else if (a == "--no-synthetic") {
      options.synthetic = false;
    } else if (a == "--no-stream") {
      stream = false;
    } else if (a == "--json" || a == "--dataset" || a == "--shared-data" ||
               a == "--principal-point-offset" || a == "--seed" || a == "--frame-step" ||
               a == "--extra-levels-after-drop") {
      if (i + 1 >= args.size()) return Usage(std::string(a) + " needs a value");
      const std::string v(args[++i]);
      if (a == "--json") json_path = v;
      if (a == "--dataset") options.datasets.push_back(v);
      if (a == "--shared-data") shared = v;
      // Counts, each with the least it may be.
      if (a == "--seed" || a == "--frame-step" || a == "--extra-levels-after-drop") {
        const int min = a == "--frame-step" ? 1 : 0;
        const std::optional<int> n = ParseCount(v, min);
        if (!n) {
          return Usage(absl::StrCat(std::string(a), ": a whole number >= ", min, ", not ", v));
        }
        if (a == "--seed") options.synthetic_seed = *n;
        if (a == "--frame-step") options.frame_step = *n;
        if (a == "--extra-levels-after-drop") options.extra_levels_after_drop = *n;
      }
      if (a == "--principal-point-offset") {
        char* end = nullptr;
        options.principal_point_offset_px = std::strtod(v.c_str(), &end);
        if (end == v.c_str() || *end != '\0') return Usage("--principal-point-offset: a number");
      }
    } else {
      return Usage("unknown argument " + std::string(a));
    }
  }
  if (options.datasets.empty()) {
    options.datasets.push_back(shared + "/tracking/teabox_blender");
  }
  bench::TrackBenchResult result;
  if (!stream_only) {
    absl::StatusOr<bench::TrackBenchResult> tracked = bench::RunTrackBench(options, std::cout);
    if (!tracked.ok()) {
      std::cerr << "recog-bench: " << tracked.status() << "\n";
      return 1;
    }
    result = *std::move(tracked);
  }
  std::optional<bench::StreamFigures> figures;
  if (stream) {
    absl::StatusOr<bench::StreamFigures> s =
        bench::RunStreamBench(options, options.quick ? 200 : 1000, std::cout);
    if (!s.ok()) {
      std::cerr << "recog-bench: " << s.status() << "\n";
      return 1;
    }
    figures = *s;
  }
  if (json_path.empty()) return 0;
  if (stream_only) return WriteJson(json_path, bench::StreamBenchJson(*figures));
  return WriteJson(json_path,
                   bench::TrackBenchJson(result, figures.has_value() ? &*figures : nullptr));
}

int RunSnake(const std::vector<std::string_view>& args, const std::string& command) {
  bench::SnakeBenchOptions options;
  std::string json_path;
  std::string shared = DefaultSharedData();
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string_view a = args[i];
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--quick") {
      options.quick = true;
    } else if (a == "--json" || a == "--shared-data" || a == "--picture" || a == "--seed") {
      if (i + 1 >= args.size()) return Usage(std::string(a) + " needs a value");
      const std::string v(args[++i]);
      if (a == "--json") json_path = v;
      if (a == "--shared-data") shared = v;
      if (a == "--picture") options.picture = v;
      if (a == "--seed") {
        const std::optional<int> n = ParseCount(v, 0);
        if (!n) return Usage("--seed: a whole number >= 0, not " + v);
        options.seed = *n;
      }
    } else {
      return Usage("unknown argument " + std::string(a));
    }
  }
  options.videos = {shared + "/tracking/motion/video.avi",
                    std::string(RECOG_OPENCV_DOC_DATA_DIR) + "/vtest.avi"};
  return Report(bench::RunSnakeBench(options, std::cerr), bench::PrintSnakeTable, json_path,
                [&](const bench::SnakeBenchResult& r) { return bench::SnakeJson(r, command); });
}

}  // namespace

int RunRepeatabilitySuite(const std::vector<std::string_view>& args, const std::string& command) {
  bench::SyntheticOptions options{.opencv_data = RECOG_OPENCV_DOC_DATA_DIR};
  std::string json_path;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string_view a = args[i];
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--quick") {
      options.quick = true;
    } else if (a == "--json" || a == "--opencv-data") {
      if (i + 1 >= args.size()) return Usage(std::string(a) + " needs a value");
      const std::string value(args[++i]);
      if (a == "--json") {
        json_path = value;
      } else {
        options.opencv_data = value;
      }
    } else {
      return Usage("unknown argument " + std::string(a));
    }
  }
  return Report(bench::RunRepeatability(options, std::cerr), bench::PrintRepeatabilityTable,
                json_path, [&](const std::vector<bench::RepeatabilityRow>& rows) {
                  return bench::RepeatabilityJson(rows, command);
                });
}

int RunHandEye(const std::vector<std::string_view>& args, const std::string& command) {
  bench::HandEyeBenchOptions options;
  options.shared_data = DefaultSharedData();
  std::string json_path;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string_view a = args[i];
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--json" || a == "--shared-data" || a == "--trials") {
      if (i + 1 >= args.size()) return Usage(std::string(a) + " needs a value");
      const std::string v(args[++i]);
      if (a == "--json") json_path = v;
      if (a == "--shared-data") options.shared_data = v;
      if (a == "--trials") {
        const std::optional<int> n = ParseCount(v, 1);
        if (!n) return Usage("--trials: a count >= 1");
        options.noise_trials = *n;
      }
    } else {
      return Usage("unknown argument " + std::string(a));
    }
  }
  return Report(bench::RunHandEyeBench(options, std::cerr), bench::PrintHandEyeTable, json_path,
                [&](const bench::HandEyeBenchResult& r) { return bench::HandEyeJson(r, command); });
}

int RunEm(const std::vector<std::string_view>& args, const std::string& command) {
  bench::EmBenchOptions options;
  std::string json_path;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string_view a = args[i];
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--quick") {
      options.quick = true;
    } else if (a == "--json" || a == "--seed") {
      if (i + 1 >= args.size()) return Usage(std::string(a) + " needs a value");
      const std::string v(args[++i]);
      if (a == "--json") json_path = v;
      if (a == "--seed") {
        char* end = nullptr;
        options.seed = std::strtoull(v.c_str(), &end, 10);
        if (end == v.c_str() || *end != '\0') return Usage("--seed: a non-negative integer");
      }
    } else {
      return Usage("unknown argument " + std::string(a));
    }
  }
  return Report(bench::RunEmBench(options, std::cerr), bench::PrintEmTable, json_path,
                [&](const bench::EmBenchResult& r) { return bench::EmJson(r, command); });
}

int main(int argc, char** argv) {
  // The server's heap settings. Without them, whichever pipeline touches a new image size first
  // pays the page faults of fresh buffers and the ones after it reuse its freed heap, which made
  // the order of the pipelines show in their times.
  server::ConfigureHeapForServing();
  std::vector<std::string_view> args(argv + 1, argv + argc);
  std::string command = "recog-bench";
  for (std::string_view a : args) command.append(" ").append(a);
  if (args.empty()) return Usage("missing suite");
  if (args[0] == "--help" || args[0] == "-h") {
    std::cout << kUsage;
    return 0;
  }
  if (args[0] == "planar") return RunPlanar({args.begin() + 1, args.end()}, command);
  if (args[0] == "ppf") return RunPpf({args.begin() + 1, args.end()}, command);
  if (args[0] == "track") return RunTrack({args.begin() + 1, args.end()}, false);
  if (args[0] == "stream") return RunTrack({args.begin() + 1, args.end()}, true);
  if (args[0] == "handeye") return RunHandEye({args.begin() + 1, args.end()}, command);
  if (args[0] == "snake") return RunSnake({args.begin() + 1, args.end()}, command);
  if (args[0] == "em") return RunEm({args.begin() + 1, args.end()}, command);
  if (args[0] == "repeatability") {
    return RunRepeatabilitySuite({args.begin() + 1, args.end()}, command);
  }
  return Usage("unknown suite " + std::string(args[0]));
}
