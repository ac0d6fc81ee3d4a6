#include "tests/server/test_server.h"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <utility>
#include <vector>

#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "store/sqlite_model_store.h"

namespace testing_server {

absl::StatusOr<std::unique_ptr<TestServer>> TestServer::Start(server::ServerOptions options,
                                                              bool attach_store) {
  static std::atomic<int> counter{0};
  std::filesystem::path dir = std::filesystem::temp_directory_path() /
                              absl::StrCat("recog-server-test-", getpid(), "-", counter++);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  options.address = "127.0.0.1:0";
  absl::StatusOr<std::unique_ptr<server::RecognitionServer>> server =
      server::RecognitionServer::Start(options);
  if (!server.ok()) return server.status();
  std::unique_ptr<TestServer> test(new TestServer(std::move(dir), *std::move(server)));
  if (attach_store) {
    if (absl::Status s = test->AttachStore(); !s.ok()) return s;
  }
  return test;
}

TestServer::TestServer(std::filesystem::path dir, std::unique_ptr<server::RecognitionServer> server)
    : dir_(std::move(dir)), server_(std::move(server)) {}

TestServer::~TestServer() {
  server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
  std::error_code ignored;
  std::filesystem::remove_all(dir_, ignored);
}

absl::Status TestServer::AttachStore() {
  absl::StatusOr<std::unique_ptr<store::ModelStore>> store =
      store::OpenSqliteModelStore((dir_ / "recognition.db").string());
  if (!store.ok()) return store.status();
  server_->AttachStore(*std::move(store));
  return absl::OkStatus();
}

std::string TestServer::address() const { return absl::StrCat("127.0.0.1:", server_->port()); }

std::shared_ptr<grpc::Channel> TestServer::NewChannel() const {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(-1);
  args.SetMaxReceiveMessageSize(-1);
  return grpc::CreateCustomChannel(address(), grpc::InsecureChannelCredentials(), args);
}

std::unique_ptr<recognition::v1::Recognition::Stub> TestServer::NewStub() const {
  return recognition::v1::Recognition::NewStub(NewChannel());
}

server::ServerOptions QuietOptions() {
  server::ServerOptions options;
  options.service.log_rpcs = std::getenv("RECOG_TEST_LOG") != nullptr;
  options.service.max_concurrent = 2;
  options.service.max_queue = 4;
  return options;
}

cv::Mat TexturedImage(int width, int height, uint64_t seed) {
  std::mt19937 rng(static_cast<uint32_t>(seed));
  std::uniform_int_distribution<int> gray(0, 255), x(0, width - 1), y(0, height - 1), size(4, 40);
  cv::Mat image(height, width, CV_8UC1, cv::Scalar(gray(rng)));
  for (int i = 0; i < 120; ++i) {
    const cv::Point p(x(rng), y(rng));
    switch (i % 3) {
      case 0:
        cv::rectangle(image, cv::Rect(p, cv::Size(size(rng), size(rng))), gray(rng), cv::FILLED);
        break;
      case 1:
        cv::ellipse(image, p, cv::Size(size(rng), size(rng)), gray(rng) % 180, 0, 360, gray(rng),
                    cv::FILLED);
        break;
      default:
        cv::line(image, p, cv::Point(x(rng), y(rng)), gray(rng), 1 + size(rng) / 10);
    }
  }
  cv::GaussianBlur(image, image, cv::Size(), 0.8);
  return image;
}

cv::Mat NoiseImage(int width, int height, uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat image(height, width, CV_8UC1);
  rng.fill(image, cv::RNG::UNIFORM, 0, 256);
  return image;
}

void PoseToProto(const vision::SE3& pose, recognition::v1::Pose& out) {
  for (int i = 0; i < 9; ++i) out.add_rotation(pose.rotation()(i / 3, i % 3));
  for (int i = 0; i < 3; ++i) out.add_translation(pose.translation()(i));
}

vision::SE3 PoseFromProto(const recognition::v1::Pose& pose) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = pose.rotation(i);
  const Eigen::Vector3d t(pose.translation(0), pose.translation(1), pose.translation(2));
  return vision::SE3(vision::NearestRotation(r), t);
}

std::string EncodePng(const cv::Mat& image) {
  std::vector<uchar> bytes;
  cv::imencode(".png", image, bytes);
  return std::string(bytes.begin(), bytes.end());
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return std::move(bytes).str();
}

recognition::v1::LearnObjectRequest PlanarLearnRequest(const std::string& name,
                                                       const std::string& png) {
  recognition::v1::LearnObjectRequest request;
  request.set_name(name);
  request.mutable_planar()->set_width_m(0.2);
  request.mutable_planar()->mutable_image()->mutable_encoded()->set_data(png);
  return request;
}

const char kTeaboxCao[] =
    "V1\n8\n0 0 0\n0 0 -0.08\n0.165 0 -0.08\n0.165 0 0\n0.165 0.068 0\n0.165 0.068 -0.08\n"
    "0 0.068 -0.08\n0 0.068 0\n0\n0\n6\n4 0 1 2 3\n4 1 6 5 2\n4 4 5 6 7\n4 0 3 4 7\n"
    "4 5 4 3 2\n4 0 7 6 1\n0\n0\n";

void AddTeaboxFace(recognition::v1::PlanarSource& planar, int width, int height) {
  const double w = width, h = height;
  const double image[4][2] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
  const double cad[4][3] = {{0, 0, 0}, {0.165, 0, 0}, {0.165, 0, -0.08}, {0, 0, -0.08}};
  for (int i = 0; i < 4; ++i) {
    recognition::v1::Point2& p = *planar.add_image_points();
    p.set_x(image[i][0]);
    p.set_y(image[i][1]);
    recognition::v1::Point3& q = *planar.add_cad_points();
    q.set_x(cad[i][0]);
    q.set_y(cad[i][1]);
    q.set_z(cad[i][2]);
  }
}

}  // namespace testing_server
