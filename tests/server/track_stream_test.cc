// TrackStream through a real server: the first message's checks, per-frame answers and errors,
// latest-frame-wins under a flood, cancellation, and tracking the teabox of ../shared/data.
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <grpcpp/client_context.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/server/test_server.h"
#include "tests/test_data.h"
#include "tests/vision/tracking/rendered_box.h"
#include "vision/tracking/cad_model.h"

namespace {

namespace rv1 = recognition::v1;
using testing_server::EncodePng;
using testing_server::TestServer;

// Learns `face` (a 330x160 picture of the teabox's face y = 0: .cao vertices 0, 3, 2, 1 at its
// top-left, top-right, bottom-right and bottom-left corners) with the teabox's CAD model.
rv1::LearnObjectRequest TeaboxFaceRequest(const std::string& name, const cv::Mat& face) {
  rv1::LearnObjectRequest request;
  request.set_name(name);
  rv1::PlanarSource& planar = *request.mutable_planar();
  planar.set_width_m(0.165);
  planar.mutable_image()->mutable_encoded()->set_data(EncodePng(face));
  testing_server::AddTeaboxFace(planar, face.cols, face.rows);
  planar.mutable_cad_model()->set_format(rv1::MESH_FORMAT_CAO);
  planar.mutable_cad_model()->set_data(testing_server::kTeaboxCao);
  return request;
}

rv1::CameraIntrinsics Camera700(double cx, double cy) {
  rv1::CameraIntrinsics k;
  k.set_fx(700);
  k.set_fy(700);
  k.set_cx(cx);
  k.set_cy(cy);
  return k;
}

class TrackStreamTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server::ServerOptions options = testing_server::QuietOptions();
    absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start(options);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    stub_ = server_->NewStub();
  }

  std::string Learn(const rv1::LearnObjectRequest& request) {
    grpc::ClientContext context;
    rv1::LearnObjectResponse response;
    const grpc::Status status = stub_->LearnObject(&context, request, &response);
    EXPECT_TRUE(status.ok()) << status.error_message();
    return response.object().id();
  }

  std::string LearnTrackable() {
    return Learn(TeaboxFaceRequest("teabox", testing_server::TexturedImage(330, 160, 5)));
  }

  // Opens a stream with `first`, half-closes it and returns how it ended.
  grpc::Status OpenAndClose(const rv1::TrackRequest& first) {
    grpc::ClientContext context;
    auto stream = stub_->TrackStream(&context);
    stream->Write(first);
    stream->WritesDone();
    rv1::TrackResponse response;
    while (stream->Read(&response)) {
    }
    return stream->Finish();
  }

  static rv1::TrackRequest FrameMessage(uint64_t id, const std::string& png) {
    rv1::TrackRequest request;
    request.set_frame_id(id);
    request.mutable_frame()->mutable_encoded()->set_data(png);
    return request;
  }

  std::unique_ptr<TestServer> server_;
  std::unique_ptr<rv1::Recognition::Stub> stub_;
};

TEST_F(TrackStreamTest, FirstMessageIsChecked) {
  const std::string id = LearnTrackable();
  rv1::TrackRequest first;
  EXPECT_EQ(OpenAndClose(first).error_code(), grpc::StatusCode::INVALID_ARGUMENT);  // no object
  first.set_object_id("31337");
  EXPECT_EQ(OpenAndClose(first).error_code(), grpc::StatusCode::NOT_FOUND);
  first.set_object_id(id);
  grpc::Status status = OpenAndClose(first);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("intrinsics"), std::string::npos) << status.error_message();
  *first.mutable_intrinsics() = Camera700(160, 120);
  first.mutable_intrinsics()->set_fy(-1);
  EXPECT_EQ(OpenAndClose(first).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  *first.mutable_intrinsics() = Camera700(160, 120);
  for (int i = 0; i < 8; ++i) first.mutable_initial_pose()->add_rotation(i == 0 || i == 4);
  first.mutable_initial_pose()->add_translation(0);
  status = OpenAndClose(first);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("initial_pose"), std::string::npos);
  first.mutable_initial_pose()->add_rotation(2);  // 9 values now, but not a rotation
  first.mutable_initial_pose()->add_translation(0);
  first.mutable_initial_pose()->add_translation(0.5);
  EXPECT_EQ(OpenAndClose(first).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  first.clear_initial_pose();
  first.set_detection(static_cast<rv1::DetectionMode>(7));
  status = OpenAndClose(first);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("detection"), std::string::npos) << status.error_message();
  first.set_detection(rv1::DETECTION_MODE_UNSPECIFIED);
  first.set_version(9);
  EXPECT_EQ(OpenAndClose(first).error_code(), grpc::StatusCode::NOT_FOUND);
  // A good first message and no frame: the stream ends cleanly on half-close.
  first.set_version(0);
  EXPECT_TRUE(OpenAndClose(first).ok());
}

TEST_F(TrackStreamTest, AnObjectWithoutCadModelCannotBeTracked) {
  rv1::LearnObjectRequest request =
      TeaboxFaceRequest("poster", testing_server::TexturedImage(330, 160, 6));
  request.mutable_planar()->clear_cad_model();
  rv1::TrackRequest first;
  first.set_object_id(Learn(request));
  *first.mutable_intrinsics() = Camera700(160, 120);
  const grpc::Status status = OpenAndClose(first);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(status.error_message().find("CAD model"), std::string::npos) << status.error_message();
}

TEST_F(TrackStreamTest, EachFrameGetsItsAnswerAndBadFramesDoNotTearTheStream) {
  rv1::TrackRequest first = FrameMessage(1, EncodePng(testing_server::NoiseImage(320, 240, 1)));
  first.set_object_id(LearnTrackable());
  *first.mutable_intrinsics() = Camera700(160, 120);
  first.set_detection(rv1::DETECTION_MODE_IN_FRAME);  // each frame waits for its detection
  first.mutable_capture_time()->set_seconds(1700000000);
  first.mutable_capture_time()->set_nanos(5000);

  grpc::ClientContext context;
  auto stream = stub_->TrackStream(&context);
  std::vector<rv1::TrackRequest> sent = {
      first, FrameMessage(2, "\x89PNG\r\n\x1a\nnot really"), rv1::TrackRequest(),
      FrameMessage(4, EncodePng(testing_server::NoiseImage(200, 100, 2))),
      FrameMessage(5, EncodePng(testing_server::NoiseImage(320, 240, 3)))};
  sent[2].set_frame_id(3);  // a message with no frame
  std::vector<rv1::TrackResponse> answers;
  for (const rv1::TrackRequest& request : sent) {
    ASSERT_TRUE(stream->Write(request));
    rv1::TrackResponse response;
    ASSERT_TRUE(stream->Read(&response));  // one at a time: nothing is dropped
    answers.push_back(response);
  }
  stream->WritesDone();
  rv1::TrackResponse extra;
  EXPECT_FALSE(stream->Read(&extra));
  const grpc::Status status = stream->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();

  ASSERT_EQ(answers.size(), 5u);
  for (size_t i = 0; i < answers.size(); ++i) {
    EXPECT_EQ(answers[i].frame_id(), i + 1);
    EXPECT_EQ(answers[i].dropped_frames(), 0u);
    EXPECT_FALSE(answers[i].tracked());
    EXPECT_GE(answers[i].latency_ms(), 0);
  }
  // Noise holds no teabox: the detector ran and found nothing.
  EXPECT_EQ(answers[0].state(), rv1::TRACK_STATE_INITIALIZING);
  EXPECT_TRUE(answers[0].detected());
  EXPECT_EQ(answers[0].capture_time().seconds(), 1700000000);
  EXPECT_EQ(answers[0].capture_time().nanos(), 5000);
  for (int i : {1, 2, 3}) {
    EXPECT_EQ(answers[i].state(), rv1::TRACK_STATE_FRAME_ERROR) << i;
    EXPECT_FALSE(answers[i].error().empty()) << i;
  }
  EXPECT_NE(answers[3].error().find("320x240"), std::string::npos) << answers[3].error();
  EXPECT_EQ(answers[4].state(), rv1::TRACK_STATE_INITIALIZING);
}

TEST_F(TrackStreamTest, TheLatestFrameWinsAndDropsAreCounted) {
  rv1::TrackRequest first;
  first.set_object_id(LearnTrackable());
  *first.mutable_intrinsics() = Camera700(320, 240);
  first.set_detection(rv1::DETECTION_MODE_IN_FRAME);
  grpc::ClientContext context;
  auto stream = stub_->TrackStream(&context);
  ASSERT_TRUE(stream->Write(first));
  // Far faster than frames of busy noise can be searched for the object in each frame's turn.
  constexpr int kFrames = 30;
  const std::string png = EncodePng(testing_server::NoiseImage(640, 480, 9));
  for (int i = 1; i <= kFrames; ++i) ASSERT_TRUE(stream->Write(FrameMessage(i, png)));
  stream->WritesDone();
  std::vector<rv1::TrackResponse> answers;
  rv1::TrackResponse response;
  while (stream->Read(&response)) answers.push_back(response);
  ASSERT_TRUE(stream->Finish().ok());

  ASSERT_FALSE(answers.empty());
  for (size_t i = 1; i < answers.size(); ++i) {
    EXPECT_GT(answers[i].frame_id(), answers[i - 1].frame_id());
    EXPECT_GE(answers[i].dropped_frames(), answers[i - 1].dropped_frames());
  }
  // Every frame was answered or dropped, the newest always answered.
  EXPECT_EQ(answers.back().frame_id(), static_cast<uint64_t>(kFrames));
  EXPECT_EQ(answers.size() + answers.back().dropped_frames(), static_cast<size_t>(kFrames));
  EXPECT_GT(answers.back().dropped_frames(), 0u);
}

// A message without a frame between two frames is a frame the tracker never saw, as a dropped one
// would be: the teabox moved about 20 px since the last frame it tracked, and the next frame is
// searched from a coarser level first (vision::TrackSessionOptions::extra_levels_after_drop),
// which reaches it. Searched at full resolution only, the box is lost there.
TEST_F(TrackStreamTest, AFrameAfterOneNotTrackedIsSearchedFarther) {
  absl::StatusOr<vision::CadModel> teabox = vision::ParseCao(testing_server::kTeaboxCao);
  ASSERT_TRUE(teabox.ok()) << teabox.status();
  const vision::PinholeCamera camera =
      *vision::PinholeCamera::Create(700, 700, 320, 240, {}, 640, 480);
  const vision::SE3 centred(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-0.0825, -0.034, 0.04));
  const vision::SE3 last = vision::testing_box::LookAt(Eigen::Vector3d(1, -0.7, 0.8), 0.5) * centred;
  const vision::SE3 moved =
      vision::SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.012, -0.006, 0)) * last;
  ASSERT_GT(vision::testing_box::CornerErrorPx(*teabox, camera, last, moved), 18);

  rv1::TrackRequest first =
      FrameMessage(1, EncodePng(vision::testing_box::Render(*teabox, camera, last)));
  first.set_object_id(LearnTrackable());
  *first.mutable_intrinsics() = Camera700(320, 240);
  const Eigen::Matrix3d r = last.rotation();
  for (int i = 0; i < 9; ++i) first.mutable_initial_pose()->add_rotation(r(i / 3, i % 3));
  for (int i = 0; i < 3; ++i) first.mutable_initial_pose()->add_translation(last.translation()[i]);
  rv1::TrackRequest no_frame;
  no_frame.set_frame_id(2);
  grpc::ClientContext context;
  auto stream = stub_->TrackStream(&context);
  std::vector<rv1::TrackResponse> answers;
  for (const rv1::TrackRequest& request :
       {first, no_frame,
        FrameMessage(3, EncodePng(vision::testing_box::Render(*teabox, camera, moved)))}) {
    ASSERT_TRUE(stream->Write(request));
    rv1::TrackResponse response;
    ASSERT_TRUE(stream->Read(&response));
    answers.push_back(response);
  }
  stream->WritesDone();
  ASSERT_TRUE(stream->Finish().ok());
  EXPECT_EQ(answers[0].state(), rv1::TRACK_STATE_TRACKING) << answers[0].error();
  EXPECT_EQ(answers[1].state(), rv1::TRACK_STATE_FRAME_ERROR);
  ASSERT_EQ(answers[2].state(), rv1::TRACK_STATE_TRACKING) << answers[2].error();
  const rv1::Pose& pose = answers[2].pose();
  EXPECT_LT((Eigen::Vector3d(pose.translation(0), pose.translation(1), pose.translation(2)) -
             moved.translation()).norm(),
            0.002);
}

TEST_F(TrackStreamTest, CancellingEndsTheStream) {
  rv1::TrackRequest first;
  first.set_object_id(LearnTrackable());
  *first.mutable_intrinsics() = Camera700(160, 120);
  grpc::ClientContext context;
  auto stream = stub_->TrackStream(&context);
  ASSERT_TRUE(stream->Write(first));
  ASSERT_TRUE(stream->Write(FrameMessage(1, EncodePng(testing_server::NoiseImage(320, 240, 1)))));
  rv1::TrackResponse response;
  ASSERT_TRUE(stream->Read(&response));
  context.TryCancel();
  while (stream->Read(&response)) {
  }
  EXPECT_EQ(stream->Finish().error_code(), grpc::StatusCode::CANCELLED);
  // The server is still there for the next stream.
  EXPECT_TRUE(OpenAndClose(first).ok());
}

}  // namespace

namespace {

// A dark disc of radius 30 moving 4 px a frame to the right over a still, lightly textured
// background: the contour mode must find it and follow it with no learned object.
TEST_F(TrackStreamTest, ContourModeFollowsAMovingDisc) {
  const cv::Mat background = testing_server::NoiseImage(320, 240, 7);
  cv::Mat smooth;
  cv::GaussianBlur(background, smooth, cv::Size(0, 0), 3);
  smooth = smooth / 4 + 150;  // a calm, bright background
  grpc::ClientContext context;
  auto stream = stub_->TrackStream(&context);
  rv1::TrackResponse last;
  int tracked = 0;
  cv::Point centre;
  for (int i = 0; i < 12; ++i) {
    cv::Mat frame = smooth.clone();
    centre = cv::Point(100 + 4 * i, 120);
    cv::circle(frame, centre, 30, cv::Scalar(40), cv::FILLED, cv::LINE_AA);
    rv1::TrackRequest request = FrameMessage(i + 1, EncodePng(frame));
    if (i == 0) request.set_mode(rv1::TRACK_MODE_CONTOUR);
    ASSERT_TRUE(stream->Write(request));
    ASSERT_TRUE(stream->Read(&last));
    EXPECT_EQ(last.frame_id(), static_cast<uint64_t>(i + 1));
    tracked += last.tracked() ? 1 : 0;
  }
  stream->WritesDone();
  const grpc::Status status = stream->Finish();
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_GE(tracked, 9);
  ASSERT_TRUE(last.tracked());
  ASSERT_GE(last.polygon_size(), 8);
  double x = 0, y = 0;
  for (const rv1::Point2& p : last.polygon()) x += p.x(), y += p.y();
  EXPECT_NEAR(x / last.polygon_size(), centre.x, 5);
  EXPECT_NEAR(y / last.polygon_size(), centre.y, 5);
  EXPECT_NEAR(last.region().width(), 60, 10);
  EXPECT_GT(last.quality(), 0.5);
}

TEST_F(TrackStreamTest, ContourModeTakesNoObject) {
  rv1::TrackRequest first;
  first.set_mode(rv1::TRACK_MODE_CONTOUR);
  first.set_object_id("1");
  grpc::Status status = OpenAndClose(first);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("mode CONTOUR"), std::string::npos)
      << status.error_message();
  first.clear_object_id();
  first.set_detection(rv1::DETECTION_MODE_BESIDE_TRACKING);
  status = OpenAndClose(first);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("detection"), std::string::npos)
      << status.error_message();
}

// By default detections run beside the tracking: the first frame is answered before its detection
// ends, and a later frame carries the detection's outcome (on noise: nothing found). Half-closing
// while a detection runs ends the stream cleanly.
TEST_F(TrackStreamTest, DetectionsRunBesideTheTrackingByDefault) {
  rv1::TrackRequest first;
  first.set_object_id(LearnTrackable());
  *first.mutable_intrinsics() = Camera700(320, 240);
  grpc::ClientContext context;
  auto stream = stub_->TrackStream(&context);
  ASSERT_TRUE(stream->Write(first));
  const std::string png = EncodePng(testing_server::NoiseImage(640, 480, 9));
  std::vector<rv1::TrackResponse> answers;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  for (uint64_t id = 1; answers.empty() || !answers.back().detected(); ++id) {
    ASSERT_LT(std::chrono::steady_clock::now(), give_up) << "no detection ended";
    ASSERT_TRUE(stream->Write(FrameMessage(id, png)));
    rv1::TrackResponse response;
    ASSERT_TRUE(stream->Read(&response));
    EXPECT_EQ(response.frame_id(), id);
    EXPECT_EQ(response.state(), rv1::TRACK_STATE_INITIALIZING) << response.error();
    answers.push_back(response);
  }
  EXPECT_FALSE(answers.front().detected());  // answered while its detection had just begun
  // The next detection starts on the frame that took this one's outcome; close while it runs.
  stream->WritesDone();
  rv1::TrackResponse extra;
  EXPECT_FALSE(stream->Read(&extra));
  const grpc::Status status = stream->Finish();
  EXPECT_TRUE(status.ok()) << status.error_message();
}

}  // namespace
