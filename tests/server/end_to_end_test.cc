// Learning and recognising real pictures through a real server: the box of OpenCV's samples.
#include <array>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <string>

#include <grpcpp/client_context.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/server/test_server.h"
#include "tests/test_data.h"

namespace {

namespace rv1 = recognition::v1;
using testing_server::TestServer;

using Homography = std::array<double, 9>;

// A 3x3 matrix as text, row-major; false if the file does not hold nine numbers.
bool ReadHomography(const std::string& path, Homography& h) {
  std::ifstream in(path);
  for (double& v : h) {
    if (!(in >> v)) return false;
  }
  return true;
}

cv::Point2d Apply(const Homography& h, cv::Point2d p) {
  const double w = h[6] * p.x + h[7] * p.y + h[8];
  return {(h[0] * p.x + h[1] * p.y + h[2]) / w, (h[3] * p.x + h[4] * p.y + h[5]) / w};
}

// Mean distance between where the two homographies put the model image's corners.
double MeanCornerError(const Homography& a, const Homography& b, int width, int height) {
  const std::array<cv::Point2d, 4> corners = {cv::Point2d(0, 0), cv::Point2d(width - 1, 0),
                                              cv::Point2d(width - 1, height - 1),
                                              cv::Point2d(0, height - 1)};
  double sum = 0;
  for (const cv::Point2d& c : corners) sum += cv::norm(Apply(a, c) - Apply(b, c));
  return sum / corners.size();
}

class EndToEndTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<std::unique_ptr<TestServer>> server =
        TestServer::Start(testing_server::QuietOptions());
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    stub_ = server_->NewStub();
  }

  // Learns the picture at `path` as `name`; the returned ref has an empty id on failure.
  rv1::ObjectRef Learn(const std::string& name, const std::string& path, double width_m) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
    rv1::LearnObjectRequest request =
        testing_server::PlanarLearnRequest(name, testing_server::ReadFile(path));
    request.mutable_planar()->set_width_m(width_m);
    rv1::LearnObjectResponse response;
    grpc::Status status = stub_->LearnObject(&context, request, &response);
    EXPECT_TRUE(status.ok()) << status.error_message();
    return response.object();
  }

  grpc::Status Recognize(const std::string& bytes, rv1::PlanarPipeline pipeline,
                         rv1::RecognizeResponse* response) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
    rv1::RecognizeRequest request;
    request.mutable_image()->mutable_encoded()->set_data(bytes);
    request.set_planar_pipeline(pipeline);
    return stub_->Recognize(&context, request, response);
  }

  static int PresentCount(const rv1::RecognizeResponse& response) {
    int present = 0;
    for (const rv1::Detection& d : response.detections()) present += d.present();
    return present;
  }

  // Recognises box_in_scene with `pipeline` and checks the box against the reference homography.
  void ExpectBoxFound(rv1::PlanarPipeline pipeline) {
    RECOG_REQUIRE_FILE(model_path, testdata::OpencvDoc("box.png"));
    RECOG_REQUIRE_FILE(scene_path, testdata::OpencvDoc("box_in_scene.png"));
    RECOG_REQUIRE_FILE(reference_path, testdata::Shared("2d/box/box_in_scene.H_ref.txt"));
    Homography reference;
    ASSERT_TRUE(ReadHomography(reference_path, reference)) << reference_path;
    const cv::Mat model = cv::imread(model_path, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(model.empty());

    const rv1::ObjectRef box = Learn("box", model_path, 0.12);
    ASSERT_FALSE(box.id().empty());
    rv1::RecognizeResponse response;
    grpc::Status status = Recognize(testing_server::ReadFile(scene_path), pipeline, &response);
    ASSERT_TRUE(status.ok()) << status.error_message();
    ASSERT_GE(response.detections_size(), 1);
    const rv1::Detection& best = response.detections(0);
    EXPECT_EQ(best.object().id(), box.id());
    EXPECT_EQ(best.object().name(), "box");
    EXPECT_EQ(best.object().version(), 1u);
    ASSERT_TRUE(best.present()) << "score " << best.score();
    EXPECT_GE(best.score(), 0.5);
    EXPECT_LE(best.score(), 1.0);
    EXPECT_EQ(best.instance(), 0u);
    EXPECT_GT(best.inliers(), 0u);
    EXPECT_GE(best.matches(), best.inliers());
    ASSERT_EQ(best.homography_size(), 9);
    ASSERT_EQ(best.outline_size(), 4);
    Homography found;
    for (int i = 0; i < 9; ++i) found[i] = best.homography(i);
    EXPECT_LE(MeanCornerError(found, reference, model.cols, model.rows), 5.0);
    // The outline is the model's corners mapped by that homography.
    const cv::Point2d top_left = Apply(found, {0, 0});
    EXPECT_NEAR(best.outline(0).x(), top_left.x, 1.0);
    EXPECT_NEAR(best.outline(0).y(), top_left.y, 1.0);
    EXPECT_GT(response.timings().total_ms(), 0);
  }

  // Learns the box and recognises `scene`: nothing may be reported present.
  void ExpectNoBoxIn(const std::string& scene) {
    RECOG_REQUIRE_FILE(model_path, testdata::OpencvDoc("box.png"));
    ASSERT_FALSE(Learn("box", model_path, 0.12).id().empty());
    rv1::RecognizeResponse response;
    grpc::Status status = Recognize(scene, rv1::PLANAR_PIPELINE_DEFAULT, &response);
    ASSERT_TRUE(status.ok()) << status.error_message();
    EXPECT_EQ(PresentCount(response), 0);
    // The absent object is still accounted for.
    ASSERT_EQ(response.detections_size(), 1);
    EXPECT_EQ(response.detections(0).object().name(), "box");
    EXPECT_FALSE(response.detections(0).present());
    EXPECT_EQ(response.detections(0).instance(), 0u);
  }

  std::unique_ptr<TestServer> server_;
  std::unique_ptr<rv1::Recognition::Stub> stub_;
};

TEST_F(EndToEndTest, BoxFoundInScene) { ExpectBoxFound(rv1::PLANAR_PIPELINE_DEFAULT); }

// The paper's pipeline (LMedS) is not expected to find the box: fewer than half its matches in
// box_in_scene are inliers. A clean synthetic warp it does find.
TEST_F(EndToEndTest, BothPipelinesFindAWarpedPicture) {
  const cv::Mat model = testing_server::TexturedImage(320, 240, 11);
  const std::string model_png = testing_server::EncodePng(model);
  grpc::ClientContext context;
  rv1::LearnObjectResponse learned;
  ASSERT_TRUE(
      stub_
          ->LearnObject(&context, testing_server::PlanarLearnRequest("poster", model_png), &learned)
          .ok());

  const double a = 25 * CV_PI / 180, s = 0.9;
  const Homography truth = {
      s * std::cos(a), -s * std::sin(a), 200, s * std::sin(a), s * std::cos(a), 60, 0, 0, 1};
  // A plain background: the paper's LMedS needs most matches right (clutter is the bench's job).
  cv::Mat scene(480, 640, CV_8UC1, cv::Scalar(128));
  const cv::Mat h(3, 3, CV_64F, const_cast<double*>(truth.data()));
  cv::Mat warped, mask;
  cv::warpPerspective(model, warped, h, scene.size());
  cv::warpPerspective(cv::Mat(model.size(), CV_8UC1, cv::Scalar(255)), mask, h, scene.size(),
                      cv::INTER_NEAREST);
  warped.copyTo(scene, mask);
  const std::string scene_png = testing_server::EncodePng(scene);

  for (rv1::PlanarPipeline pipeline : {rv1::PLANAR_PIPELINE_DEFAULT, rv1::PLANAR_PIPELINE_PAPER}) {
    SCOPED_TRACE(rv1::PlanarPipeline_Name(pipeline));
    rv1::RecognizeResponse response;
    grpc::Status status = Recognize(scene_png, pipeline, &response);
    ASSERT_TRUE(status.ok()) << status.error_message();
    ASSERT_GE(response.detections_size(), 1);
    const rv1::Detection& best = response.detections(0);
    ASSERT_TRUE(best.present()) << "score " << best.score();
    ASSERT_EQ(best.homography_size(), 9);
    Homography found;
    for (int i = 0; i < 9; ++i) found[i] = best.homography(i);
    EXPECT_LE(MeanCornerError(found, truth, model.cols, model.rows), 3.0);
  }
}

TEST_F(EndToEndTest, NoBoxInBaboon) {
  RECOG_REQUIRE_FILE(baboon, testdata::OpencvDoc("baboon.jpg"));
  ExpectNoBoxIn(testing_server::ReadFile(baboon));
}

TEST_F(EndToEndTest, NoBoxInNoise) {
  ExpectNoBoxIn(testing_server::EncodePng(testing_server::NoiseImage(640, 480, 7)));
}

// A second version is a new cache key: recognition runs against the latest version at once.
TEST_F(EndToEndTest, RelearnedVersionIsUsed) {
  RECOG_REQUIRE_FILE(model_path, testdata::OpencvDoc("box.png"));
  RECOG_REQUIRE_FILE(scene_path, testdata::OpencvDoc("box_in_scene.png"));
  const rv1::ObjectRef box = Learn("box", model_path, 0.12);
  ASSERT_FALSE(box.id().empty());
  const std::string scene = testing_server::ReadFile(scene_path);
  rv1::RecognizeResponse before;
  ASSERT_TRUE(Recognize(scene, rv1::PLANAR_PIPELINE_DEFAULT, &before).ok());
  ASSERT_GE(before.detections_size(), 1);
  EXPECT_EQ(before.detections(0).object().version(), 1u);

  grpc::ClientContext context;
  rv1::LearnObjectRequest again =
      testing_server::PlanarLearnRequest("", testing_server::ReadFile(model_path));
  again.set_object_id(box.id());
  rv1::LearnObjectResponse learned;
  ASSERT_TRUE(stub_->LearnObject(&context, again, &learned).ok());

  rv1::RecognizeResponse after;
  ASSERT_TRUE(Recognize(scene, rv1::PLANAR_PIPELINE_DEFAULT, &after).ok());
  ASSERT_GE(after.detections_size(), 1);
  EXPECT_EQ(after.detections(0).object().version(), 2u);
  EXPECT_TRUE(after.detections(0).present());
}

}  // namespace
