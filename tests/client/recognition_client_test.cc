// The client library against an in-process server.
#include "client/recognition_client.h"

#include <chrono>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "server/admission_gate.h"
#include "tests/server/test_server.h"

namespace {

namespace rv1 = recognition::v1;
using testing_server::EncodePng;
using testing_server::TestServer;
using testing_server::TexturedImage;

class RecognitionClientTest : public ::testing::Test {
 protected:
  void Start(server::ServerOptions options = testing_server::QuietOptions()) {
    absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start(options);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
  }

  void SetUp() override { Start(); }

  std::unique_ptr<TestServer> server_;
};

TEST_F(RecognitionClientTest, CatalogueRoundTrip) {
  const client::RecognitionClient client(server_->address());
  absl::StatusOr<rv1::ListObjectsResponse> empty = client.ListObjects({});
  ASSERT_TRUE(empty.ok()) << empty.status();
  EXPECT_EQ(empty->objects_size(), 0);

  const std::string png = EncodePng(TexturedImage(320, 240, 1));
  absl::StatusOr<rv1::LearnObjectResponse> learned =
      client.LearnObject(testing_server::PlanarLearnRequest("poster", png));
  ASSERT_TRUE(learned.ok()) << learned.status();
  EXPECT_EQ(learned->object().name(), "poster");
  EXPECT_EQ(learned->object().version(), 1u);

  rv1::RecognizeRequest recognize;
  recognize.mutable_image()->mutable_encoded()->set_data(png);
  absl::StatusOr<rv1::RecognizeResponse> found = client.Recognize(recognize);
  ASSERT_TRUE(found.ok()) << found.status();
  ASSERT_GE(found->detections_size(), 1);
  EXPECT_EQ(found->detections(0).object().id(), learned->object().id());
  EXPECT_TRUE(found->detections(0).present());  // the model picture itself

  rv1::GetObjectRequest get;
  get.set_name("poster");
  absl::StatusOr<rv1::GetObjectResponse> got = client.GetObject(get);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->object().id(), learned->object().id());
  EXPECT_EQ(got->object().versions_size(), 1);

  rv1::DeleteObjectRequest del;
  del.set_object_id(learned->object().id());
  absl::StatusOr<rv1::DeleteObjectResponse> deleted = client.DeleteObject(del);
  ASSERT_TRUE(deleted.ok()) << deleted.status();
  EXPECT_EQ(deleted->deleted_versions(), 1u);
}

TEST_F(RecognitionClientTest, ErrorsKeepCodeAndMessage) {
  const client::RecognitionClient client(server_->address());
  rv1::GetObjectRequest get;
  get.set_object_id("31337");
  absl::StatusOr<rv1::GetObjectResponse> missing = client.GetObject(get);
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("31337"), absl::string_view::npos);

  EXPECT_EQ(client.EstimatePose({}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(client.LearnObject({}).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(RecognitionClientTest, TrackStreamAnswersEachMessageInStep) {
  const client::RecognitionClient client(server_->address());
  rv1::LearnObjectRequest learn = testing_server::PlanarLearnRequest(
      "teabox", EncodePng(TexturedImage(330, 160, 3)));
  testing_server::AddTeaboxFace(*learn.mutable_planar(), 330, 160);
  learn.mutable_planar()->mutable_cad_model()->set_format(rv1::MESH_FORMAT_CAO);
  learn.mutable_planar()->mutable_cad_model()->set_data(testing_server::kTeaboxCao);
  absl::StatusOr<rv1::LearnObjectResponse> learned = client.LearnObject(learn);
  ASSERT_TRUE(learned.ok()) << learned.status();

  std::unique_ptr<client::TrackStreamCall> call = client.OpenTrackStream();
  rv1::TrackRequest first;
  first.set_object_id(learned->object().id());
  first.mutable_intrinsics()->set_fx(700);
  first.mutable_intrinsics()->set_fy(700);
  first.mutable_intrinsics()->set_cx(160);
  first.mutable_intrinsics()->set_cy(120);
  absl::StatusOr<rv1::TrackResponse> answer = call->Send(first);  // no frame: no answer
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_EQ(answer->state(), rv1::TRACK_STATE_UNSPECIFIED);

  rv1::TrackRequest empty;
  empty.set_frame_id(1);
  answer = call->Send(empty);  // a later message without a frame is answered as a bad frame
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_EQ(answer->frame_id(), 1u);
  EXPECT_EQ(answer->state(), rv1::TRACK_STATE_FRAME_ERROR);

  rv1::TrackRequest frame;
  frame.set_frame_id(2);
  frame.mutable_frame()->mutable_encoded()->set_data(
      EncodePng(testing_server::NoiseImage(320, 240, 4)));
  answer = call->Send(frame);
  ASSERT_TRUE(answer.ok()) << answer.status();
  EXPECT_EQ(answer->frame_id(), 2u);
  EXPECT_EQ(answer->state(), rv1::TRACK_STATE_INITIALIZING);
  EXPECT_TRUE(call->Finish().ok());
}

TEST_F(RecognitionClientTest, ServingFollowsTheStore) {
  absl::StatusOr<std::unique_ptr<TestServer>> starting =
      TestServer::Start(testing_server::QuietOptions(), /*attach_store=*/false);
  ASSERT_TRUE(starting.ok()) << starting.status();
  const client::RecognitionClient client((*starting)->address());
  absl::StatusOr<bool> before = client.Serving();
  ASSERT_TRUE(before.ok()) << before.status();
  EXPECT_FALSE(*before);
  ASSERT_TRUE((*starting)->AttachStore().ok());
  absl::StatusOr<bool> after = client.Serving();
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_TRUE(*after);
}

TEST_F(RecognitionClientTest, UnreachableServerIsUnavailable) {
  const int port = server_->server().port();
  server_.reset();
  const client::RecognitionClient client("127.0.0.1:" + std::to_string(port));
  EXPECT_EQ(client.ListObjects({}).status().code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(client.Serving().status().code(), absl::StatusCode::kUnavailable);
}

TEST_F(RecognitionClientTest, EveryCallHasTheConfiguredDeadline) {
  auto gate = std::make_shared<server::AdmissionGate>(1, 4);
  server::ServerOptions options = testing_server::QuietOptions();
  options.service.gate = gate;
  Start(options);
  auto busy = gate->Enter(std::chrono::system_clock::now(), nullptr);
  ASSERT_TRUE(busy.ok());

  client::ClientOptions short_deadline;
  short_deadline.deadline = absl::Milliseconds(200);
  const client::RecognitionClient client(server_->address(), short_deadline);
  rv1::RecognizeRequest request;
  request.mutable_image()->mutable_encoded()->set_data(EncodePng(TexturedImage(64, 64, 2)));
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(client.Recognize(request).status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  // The deadline is per call, counted from each call's start.
  EXPECT_EQ(client.Recognize(request).status().code(), absl::StatusCode::kDeadlineExceeded);
}

TEST_F(RecognitionClientTest, SendsMessagesAboveGrpcDefaultLimit) {
  const client::RecognitionClient client(server_->address());
  // 6 MB of raw gray pixels (2449x2449 < 40 MP): above gRPC's 4 MiB default, within 64 MiB.
  rv1::RecognizeRequest request;
  rv1::RawImage& raw = *request.mutable_image()->mutable_raw();
  raw.set_format(rv1::PIXEL_FORMAT_GRAY8);
  raw.set_width(2449);
  raw.set_height(2449);
  raw.set_data(std::string(2449 * 2449, '\x80'));
  absl::StatusOr<rv1::RecognizeResponse> response = client.Recognize(request);
  EXPECT_TRUE(response.ok()) << response.status();
}

TEST_F(RecognitionClientTest, SendLimitIsTheClients) {
  client::ClientOptions small;
  small.max_message_bytes = 1 << 20;
  const client::RecognitionClient client(server_->address(), small);
  rv1::RecognizeRequest request;
  request.mutable_image()->mutable_encoded()->set_data(std::string(2 << 20, 'x'));
  EXPECT_EQ(client.Recognize(request).status().code(), absl::StatusCode::kResourceExhausted);
}

}  // namespace
