#include "client/recognition_client.h"

#include <utility>

#include <grpcpp/client_context.h>
#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/channel_arguments.h>

#include "health.grpc.pb.h"

namespace client {

namespace rv1 = recognition::v1;

namespace {

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& target,
                                           const ClientOptions& options) {
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(options.max_message_bytes);
  args.SetMaxReceiveMessageSize(options.max_message_bytes);
  return grpc::CreateCustomChannel(target, grpc::InsecureChannelCredentials(), args);
}

// Both enums follow google.rpc.Code, so the code carries over unchanged.
absl::Status FromGrpc(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
}

}  // namespace

RecognitionClient::RecognitionClient(const std::string& target, ClientOptions options)
    : options_(std::move(options)),
      channel_(MakeChannel(target, options_)),
      stub_(rv1::Recognition::NewStub(channel_)) {}

template <typename Response, typename Request, typename Method>
absl::StatusOr<Response> RecognitionClient::Call(Method method, const Request& request) const {
  grpc::ClientContext context;
  context.set_deadline(absl::ToChronoTime(absl::Now() + options_.deadline));
  Response response;
  grpc::Status status = (stub_.get()->*method)(&context, request, &response);
  if (!status.ok()) return FromGrpc(status);
  return response;
}

absl::StatusOr<rv1::LearnObjectResponse> RecognitionClient::LearnObject(
    const rv1::LearnObjectRequest& request) const {
  return Call<rv1::LearnObjectResponse>(&rv1::Recognition::Stub::LearnObject, request);
}

absl::StatusOr<rv1::RecognizeResponse> RecognitionClient::Recognize(
    const rv1::RecognizeRequest& request) const {
  return Call<rv1::RecognizeResponse>(&rv1::Recognition::Stub::Recognize, request);
}

absl::StatusOr<rv1::EstimatePoseResponse> RecognitionClient::EstimatePose(
    const rv1::EstimatePoseRequest& request) const {
  return Call<rv1::EstimatePoseResponse>(&rv1::Recognition::Stub::EstimatePose, request);
}

TrackStreamCall::TrackStreamCall(const std::shared_ptr<grpc::Channel>& channel)
    : stream_(rv1::Recognition::NewStub(channel)->TrackStream(&context_)) {}

TrackStreamCall::~TrackStreamCall() {
  if (!finished_) {
    context_.TryCancel();
    (void)stream_->Finish();
  }
}

absl::StatusOr<rv1::TrackResponse> TrackStreamCall::Send(const rv1::TrackRequest& request) {
  rv1::TrackResponse response;
  const bool written = stream_->Write(request);
  const bool first = !std::exchange(started_, true);
  if (written && first && !request.has_frame()) return response;
  if (written && stream_->Read(&response)) return response;
  // The server ended the stream; its status says why.
  finished_ = true;
  const grpc::Status status = stream_->Finish();
  if (status.ok()) return absl::AbortedError("the server ended the stream");
  return FromGrpc(status);
}

absl::Status TrackStreamCall::Finish() {
  if (finished_) return absl::OkStatus();
  finished_ = true;
  stream_->WritesDone();
  rv1::TrackResponse ignored;
  while (stream_->Read(&ignored)) {
  }
  return FromGrpc(stream_->Finish());
}

std::unique_ptr<TrackStreamCall> RecognitionClient::OpenTrackStream() const {
  return std::make_unique<TrackStreamCall>(channel_);
}

absl::StatusOr<rv1::ListObjectsResponse> RecognitionClient::ListObjects(
    const rv1::ListObjectsRequest& request) const {
  return Call<rv1::ListObjectsResponse>(&rv1::Recognition::Stub::ListObjects, request);
}

absl::StatusOr<rv1::GetObjectResponse> RecognitionClient::GetObject(
    const rv1::GetObjectRequest& request) const {
  return Call<rv1::GetObjectResponse>(&rv1::Recognition::Stub::GetObject, request);
}

absl::StatusOr<rv1::DeleteObjectResponse> RecognitionClient::DeleteObject(
    const rv1::DeleteObjectRequest& request) const {
  return Call<rv1::DeleteObjectResponse>(&rv1::Recognition::Stub::DeleteObject, request);
}

absl::StatusOr<rv1::CalibrateHandEyeResponse> RecognitionClient::CalibrateHandEye(
    const rv1::CalibrateHandEyeRequest& request) const {
  return Call<rv1::CalibrateHandEyeResponse>(&rv1::Recognition::Stub::CalibrateHandEye, request);
}

absl::StatusOr<bool> RecognitionClient::Serving() const {
  const auto health = grpc::health::v1::Health::NewStub(channel_);
  grpc::ClientContext context;
  context.set_deadline(absl::ToChronoTime(absl::Now() + options_.deadline));
  grpc::health::v1::HealthCheckRequest request;  // service "": the server as a whole
  grpc::health::v1::HealthCheckResponse response;
  grpc::Status status = health->Check(&context, request, &response);
  if (!status.ok()) return FromGrpc(status);
  return response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
}

}  // namespace client
