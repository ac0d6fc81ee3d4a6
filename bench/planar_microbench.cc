// recog-microbench: per-stage timings of our planar recogniser against SIFT on one 640x480 scene
// (opencv-doc's box_in_scene.png upscaled 1.25x), one thread. Counters named x_sift_* are our time
// divided by SIFT's, both measured in the same iterations.
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/sift_pipeline.h"
#include "vision/io/image_io.h"
#include "vision/planar/planar_recognizer.h"

namespace {

using Clock = std::chrono::steady_clock;

struct Fixture {
  cv::Mat model;  // box.png
  cv::Mat scene;  // box_in_scene.png at 640x480
};

const Fixture& Data() {
  static const Fixture fixture = [] {
    const std::string dir = RECOG_OPENCV_DOC_DATA_DIR;
    Fixture f;
    f.model = cv::imread(dir + "/box.png", cv::IMREAD_GRAYSCALE);
    const cv::Mat scene = cv::imread(dir + "/box_in_scene.png", cv::IMREAD_GRAYSCALE);
    if (f.model.empty() || scene.empty()) {
      std::cerr << "recog-microbench: box.png / box_in_scene.png missing under " << dir
                << " (apt-get install opencv-doc)\n";
      std::exit(1);
    }
    cv::resize(scene, f.scene, cv::Size(640, 480), 0, 0, cv::INTER_CUBIC);
    return f;
  }();
  return fixture;
}

std::shared_ptr<const vision::PlanarCatalogue> Catalogue(const vision::PlanarOptions& options) {
  absl::StatusOr<vision::PlanarModel> model = vision::LearnPlanarModel(Data().model, 0.2, options);
  if (!model.ok()) {
    std::cerr << "recog-microbench: cannot learn box.png: " << model.status() << "\n";
    std::exit(1);
  }
  return vision::PlanarCatalogue::Build(
             {{"box", std::make_shared<const vision::PlanarModel>(*std::move(model))}},
             options.descriptor)
      .value();
}

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Returns the number of features.
size_t SiftDetectCompute(const cv::Ptr<cv::SIFT>& sift) {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  sift->detectAndCompute(Data().scene, cv::noArray(), keypoints, descriptors);
  return keypoints.size();
}

std::unique_ptr<bench::PlanarPipeline> SiftPeer() {
  std::unique_ptr<bench::PlanarPipeline> peer = bench::MakeSiftPipeline();
  peer->Learn({{"box", Data().model}});
  return peer;
}

void BM_SiftDetectCompute(benchmark::State& state) {
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
  size_t features = 0;
  for (auto _ : state) features = SiftDetectCompute(sift);
  state.counters["features"] = static_cast<double>(features);
}

void BM_SiftRecognize(benchmark::State& state) {
  std::unique_ptr<bench::PlanarPipeline> peer = SiftPeer();
  for (auto _ : state) benchmark::DoNotOptimize(peer->Recognize(Data().scene));
}

// Our feature stage alone, as RecognizePlanar times it: the API has no scene-feature entry point,
// so the whole call runs and the iteration is charged only timings.features_ms. Each iteration also
// runs SIFT detect+compute, outside the reported time, so the ratio compares runs made under the
// same machine load.
void OursFeatures(benchmark::State& state, const vision::PlanarOptions& options) {
  const auto catalogue = Catalogue(options);
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create();
  double ours_ms = 0, sift_ms = 0;
  int features = 0;
  for (auto _ : state) {
    absl::StatusOr<vision::PlanarRecognition> r =
        vision::RecognizePlanar(*catalogue, Data().scene, options);
    if (!r.ok()) {
      state.SkipWithError(r.status().ToString().c_str());
      return;
    }
    state.SetIterationTime(r->timings.features_ms / 1000);
    ours_ms += r->timings.features_ms;
    features = r->scene_features;
    const auto start = Clock::now();
    SiftDetectCompute(sift);
    sift_ms += MsSince(start);
  }
  state.counters["features"] = features;
  state.counters["x_sift_detect_compute"] = ours_ms / sift_ms;
}

// Whole recognition against the box catalogue, interleaved with the SIFT peer's whole recognition.
void OursRecognize(benchmark::State& state, const vision::PlanarOptions& options) {
  const auto catalogue = Catalogue(options);
  std::unique_ptr<bench::PlanarPipeline> peer = SiftPeer();
  double ours_ms = 0, sift_ms = 0;
  bool found = false;
  for (auto _ : state) {
    auto start = Clock::now();
    absl::StatusOr<vision::PlanarRecognition> r =
        vision::RecognizePlanar(*catalogue, Data().scene, options);
    const double ms = MsSince(start);
    if (!r.ok()) {
      state.SkipWithError(r.status().ToString().c_str());
      return;
    }
    state.SetIterationTime(ms / 1000);
    ours_ms += ms;
    found = std::any_of(r->detections.begin(), r->detections.end(),
                        [](const vision::PlanarDetection& d) { return d.present; });
    start = Clock::now();
    benchmark::DoNotOptimize(peer->Recognize(Data().scene));
    sift_ms += MsSince(start);
  }
  state.counters["found"] = found;
  state.counters["x_sift_recognize"] = ours_ms / sift_ms;
}

void BM_OursFeatures(benchmark::State& state) { OursFeatures(state, vision::PlanarOptions{}); }
void BM_OursRecognize(benchmark::State& state) { OursRecognize(state, vision::PlanarOptions{}); }
// recog-bench planar --ablation's ours-blobs: every model learned with blobs beside its corners,
// so scenes are searched for blobs too.
vision::PlanarOptions WithBlobs() {
  vision::PlanarOptions options;
  options.blob_model_corners = std::numeric_limits<int>::max();
  return options;
}
void BM_OursBlobsFeatures(benchmark::State& state) { OursFeatures(state, WithBlobs()); }
void BM_OursBlobsRecognize(benchmark::State& state) { OursRecognize(state, WithBlobs()); }
void BM_PaperFeatures(benchmark::State& state) { OursFeatures(state, vision::PaperOptions()); }
void BM_PaperRecognize(benchmark::State& state) { OursRecognize(state, vision::PaperOptions()); }

// Learning box.png, with and without its over-exposed views, and its interest points alone:
// learning's cost beyond the points is descriptor work, 4/5 of which measures the stability the
// paper's vote needs (moments at 4 displaced positions).
void BM_OursLearn(benchmark::State& state) {
  for (auto _ : state) {
    benchmark::DoNotOptimize(vision::LearnPlanarModel(Data().model, 0.2));
  }
}
void BM_OursLearnUnexposed(benchmark::State& state) {
  vision::PlanarOptions unexposed;
  unexposed.simulated_gains.clear();
  for (auto _ : state) {
    benchmark::DoNotOptimize(vision::LearnPlanarModel(Data().model, 0.2, unexposed));
  }
}
void BM_OursLearnKeypointsOnly(benchmark::State& state) {
  const int max_points = vision::PlanarOptions{}.max_model_features;
  for (auto _ : state) {
    benchmark::DoNotOptimize(vision::DetectPlanarKeypoints(Data().model, max_points));
  }
}

// A decompression bomb: a 16000x16000 PNG of zeros (about 250 KB), refused from its header with
// the server's default pixel limit. Encoding it once takes a second and 256 MB; refusing it must
// take neither.
void BM_RefusePngBomb(benchmark::State& state) {
  static const std::string bomb = [] {
    std::vector<uchar> png;
    cv::imencode(".png", cv::Mat(16000, 16000, CV_8UC1, cv::Scalar(0)), png);
    return std::string(png.begin(), png.end());
  }();
  constexpr int64_t kServerMaxPixels = 40'000'000;
  for (auto _ : state) {
    const absl::StatusOr<cv::Mat> refused = vision::DecodeGray(bomb, kServerMaxPixels);
    if (refused.ok()) state.SkipWithError("the bomb was decoded");
  }
  state.counters["png_bytes"] = static_cast<double>(bomb.size());
}

BENCHMARK(BM_RefusePngBomb)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OursLearn)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OursLearnUnexposed)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OursLearnKeypointsOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SiftDetectCompute)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SiftRecognize)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OursFeatures)->Unit(benchmark::kMillisecond)->UseManualTime();
BENCHMARK(BM_OursRecognize)->Unit(benchmark::kMillisecond)->UseManualTime();
BENCHMARK(BM_OursBlobsFeatures)->Unit(benchmark::kMillisecond)->UseManualTime();
BENCHMARK(BM_OursBlobsRecognize)->Unit(benchmark::kMillisecond)->UseManualTime();
BENCHMARK(BM_PaperFeatures)->Unit(benchmark::kMillisecond)->UseManualTime();
BENCHMARK(BM_PaperRecognize)->Unit(benchmark::kMillisecond)->UseManualTime();

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one thread, as recog-bench
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
