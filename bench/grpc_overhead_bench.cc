// What the gRPC service adds to a Recognize call: the same 640x480 scene recognised in-process
// (decode + vision::RecognizePlanar) and through a loopback RecognitionServer, alternating in every
// iteration so both see the same machine load. Counter `overhead` = grpc / in-process - 1.
//
//   build/release/bin/recog-grpc-bench --benchmark_repetitions=5
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include <benchmark/benchmark.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "client/recognition_client.h"
#include "server/heap.h"
#include "server/server.h"
#include "store/sqlite_model_store.h"
#include "vision/io/image_io.h"
#include "vision/planar/planar_recognizer.h"

namespace {

constexpr int64_t kMaxPixels = 40'000'000;

std::string ReadFile(const std::filesystem::path& path) {
  std::string bytes;
  if (FILE* f = std::fopen(path.c_str(), "rb")) {
    char buffer[1 << 16];
    size_t n;
    while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) bytes.append(buffer, n);
    std::fclose(f);
  }
  return bytes;
}

struct Fixture {
  std::filesystem::path dir;
  std::unique_ptr<server::RecognitionServer> server;
  std::unique_ptr<client::RecognitionClient> client;
  std::shared_ptr<const vision::PlanarCatalogue> catalogue;
  std::string scene_png;    // 640x480
  std::string scene_gray;   // the same, raw GRAY8
  std::string error;
};

Fixture& Setup() {
  static Fixture* fixture = [] {
    auto* f = new Fixture;
    const std::filesystem::path data = RECOG_OPENCV_DOC_DATA_DIR;
    const std::string model_png = ReadFile(data / "box.png");
    const cv::Mat scene = cv::imread((data / "box_in_scene.png").string(), cv::IMREAD_GRAYSCALE);
    if (model_png.empty() || scene.empty()) {
      f->error = "needs box.png and box_in_scene.png from opencv-doc in " + data.string();
      return f;
    }
    cv::Mat vga;
    cv::resize(scene, vga, cv::Size(640, 480), 0, 0, cv::INTER_LINEAR);
    std::vector<uchar> png;
    cv::imencode(".png", vga, png);
    f->scene_png.assign(png.begin(), png.end());
    f->scene_gray.assign(reinterpret_cast<const char*>(vga.data), vga.total());

    f->dir = std::filesystem::temp_directory_path() /
             ("recog-grpc-bench-" + std::to_string(::getpid()));
    std::filesystem::create_directories(f->dir);
    auto store = store::OpenSqliteModelStore((f->dir / "store.db").string());
    server::ServerOptions options;
    options.address = "127.0.0.1:0";
    options.service.log_rpcs = false;
    auto started = server::RecognitionServer::Start(options);
    if (!store.ok() || !started.ok()) {
      f->error = "cannot start the server: " +
                 std::string((store.ok() ? started.status() : store.status()).message());
      return f;
    }
    f->server = std::move(started).value();
    f->server->AttachStore(std::move(store).value());
    f->client = std::make_unique<client::RecognitionClient>(
        "127.0.0.1:" + std::to_string(f->server->port()));

    recognition::v1::LearnObjectRequest learn;
    learn.set_name("box");
    learn.mutable_planar()->mutable_image()->mutable_encoded()->set_data(model_png);
    learn.mutable_planar()->set_width_m(0.12);
    if (auto learned = f->client->LearnObject(learn); !learned.ok()) {
      f->error = "learn failed: " + std::string(learned.status().message());
      return f;
    }
    // The in-process side learns the same image with the same options the server uses.
    auto gray = vision::DecodeGray(model_png, kMaxPixels);
    auto model = vision::LearnPlanarModel(*gray, 0.12);
    f->catalogue = vision::PlanarCatalogue::Build(
                       {{"box", std::make_shared<const vision::PlanarModel>(
                                    std::move(model).value())}},
                       vision::DescriptorKind::kPhase)
                       .value();
    return f;
  }();
  return *fixture;
}

recognition::v1::RecognizeRequest PngRequest(const Fixture& f) {
  recognition::v1::RecognizeRequest request;
  request.mutable_image()->mutable_encoded()->set_data(f.scene_png);
  return request;
}

recognition::v1::RecognizeRequest RawRequest(const Fixture& f) {
  recognition::v1::RecognizeRequest request;
  auto* raw = request.mutable_image()->mutable_raw();
  raw->set_format(recognition::v1::PIXEL_FORMAT_GRAY8);
  raw->set_width(640);
  raw->set_height(480);
  raw->set_data(f.scene_gray);
  return request;
}

double Milliseconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

// One iteration = one in-process call and one gRPC call on the same input.
void Compare(benchmark::State& state, bool raw) {
  Fixture& f = Setup();
  if (!f.error.empty()) {
    state.SkipWithError(f.error.c_str());
    return;
  }
  const recognition::v1::RecognizeRequest request = raw ? RawRequest(f) : PngRequest(f);
  double in_process_ms = 0, grpc_ms = 0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    absl::StatusOr<cv::Mat> gray =
        raw ? vision::GrayFromRaw(f.scene_gray, vision::PixelLayout::kGray8, 640, 480, 0, kMaxPixels)
            : vision::DecodeGray(f.scene_png, kMaxPixels);
    auto local = vision::RecognizePlanar(*f.catalogue, *gray, {});
    auto t1 = std::chrono::steady_clock::now();
    auto remote = f.client->Recognize(request);
    auto t2 = std::chrono::steady_clock::now();
    if (!local.ok() || !remote.ok() || remote->detections().empty() ||
        !remote->detections(0).present()) {
      state.SkipWithError("recognition failed or did not find the box");
      return;
    }
    benchmark::DoNotOptimize(local);
    in_process_ms += Milliseconds(t1 - t0);
    grpc_ms += Milliseconds(t2 - t1);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["in_process_ms"] = in_process_ms / n;
  state.counters["grpc_ms"] = grpc_ms / n;
  state.counters["overhead"] = grpc_ms / in_process_ms - 1;
}

void BM_RecognizePng(benchmark::State& state) { Compare(state, false); }
void BM_RecognizeRawGray(benchmark::State& state) { Compare(state, true); }
BENCHMARK(BM_RecognizePng)->Unit(benchmark::kMillisecond)->MinTime(3);
BENCHMARK(BM_RecognizeRawGray)->Unit(benchmark::kMillisecond)->MinTime(3);

}  // namespace

int main(int argc, char** argv) {
  server::ConfigureHeapForServing();  // the server's own, for both sides alike
  cv::setNumThreads(1);  // as recog-bench: one thread for the algorithm on both sides
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  Fixture& f = Setup();
  if (f.server) f.server->Shutdown(std::chrono::system_clock::now());
  if (!f.dir.empty()) std::filesystem::remove_all(f.dir);
  return 0;
}
