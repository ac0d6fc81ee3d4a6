// A recognition server on a loopback port over a fresh SQLite store, and the inputs tests feed it.
#ifndef RECOGNITION_TESTS_SERVER_TEST_SERVER_H_
#define RECOGNITION_TESTS_SERVER_TEST_SERVER_H_

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <grpcpp/channel.h>
#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "recognition/v1/recognition.grpc.pb.h"
#include "server/server.h"
#include "vision/geometry/se3.h"

namespace testing_server {

class TestServer {
 public:
  // Starts on 127.0.0.1:0 with `options`; opens and attaches a store in a new temp dir unless
  // `attach_store` is false (then AttachStore does it later).
  static absl::StatusOr<std::unique_ptr<TestServer>> Start(server::ServerOptions options = {},
                                                           bool attach_store = true);
  ~TestServer();

  absl::Status AttachStore();
  std::string address() const;
  server::RecognitionServer& server() { return *server_; }
  std::shared_ptr<grpc::Channel> NewChannel() const;
  std::unique_ptr<recognition::v1::Recognition::Stub> NewStub() const;

 private:
  TestServer(std::filesystem::path dir, std::unique_ptr<server::RecognitionServer> server);

  const std::filesystem::path dir_;
  const std::unique_ptr<server::RecognitionServer> server_;
};

// Options quiet and small enough for tests: no per-call log lines unless RECOG_TEST_LOG is set.
server::ServerOptions QuietOptions();

// A picture of random rectangles, ellipses and lines: rich in corners, the same for the same seed.
cv::Mat TexturedImage(int width, int height, uint64_t seed);

// Uniform noise, the same for the same seed.
cv::Mat NoiseImage(int width, int height, uint64_t seed);

// `pose` as the API carries it (row-major), and back (the rotation made exactly orthonormal).
void PoseToProto(const vision::SE3& pose, recognition::v1::Pose& out);
vision::SE3 PoseFromProto(const recognition::v1::Pose& pose);

// PNG bytes of `image`.
std::string EncodePng(const cv::Mat& image);

// The bytes of a file; empty if it cannot be read.
std::string ReadFile(const std::string& path);

// A request learning `png` as a planar object `name` 0.2 m wide.
recognition::v1::LearnObjectRequest PlanarLearnRequest(const std::string& name,
                                                       const std::string& png);

// The teabox of ../shared/data/tracking (ViSP's tutorial model) as .cao text: 0.165 x 0.068 x
// 0.08 m, 8 vertices, 6 faces.
extern const char kTeaboxCao[];

// Ties `planar`'s picture, width x height pixels, to the teabox's face y = 0: its .cao vertices
// 0, 3, 2, 1 at the picture's top-left, top-right, bottom-right and bottom-left corners.
void AddTeaboxFace(recognition::v1::PlanarSource& planar, int width, int height);

}  // namespace testing_server

#endif  // RECOGNITION_TESTS_SERVER_TEST_SERVER_H_
