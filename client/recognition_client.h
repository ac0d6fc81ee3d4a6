// A C++ client of recognition.v1.Recognition: one method per unary RPC and a frame-by-frame
// TrackStream, errors as absl::Status with the gRPC code and message unchanged.
#ifndef RECOGNITION_CLIENT_RECOGNITION_CLIENT_H_
#define RECOGNITION_CLIENT_RECOGNITION_CLIENT_H_

#include <memory>
#include <string>

#include <grpcpp/channel.h>
#include <grpcpp/client_context.h>
#include <grpcpp/support/sync_stream.h>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "recognition/v1/recognition.grpc.pb.h"

namespace client {

struct ClientOptions {
  // Every call gives up after this long (DEADLINE_EXCEEDED).
  absl::Duration deadline = absl::Seconds(60);
  // Largest message sent or received; the server's default limit is 64 MiB too.
  int max_message_bytes = 64 << 20;
};

// One TrackStream, frame by frame: each Send writes one message and waits for its answer, so a
// caller that sends no faster than answers come back never has a frame dropped. Not thread-safe.
class TrackStreamCall {
 public:
  explicit TrackStreamCall(const std::shared_ptr<grpc::Channel>& channel);
  ~TrackStreamCall();

  // Sends `request` (the first names the object) and returns its answer. The first message
  // without a frame gets none: then the response is empty; a later one is answered
  // TRACK_STATE_FRAME_ERROR. Errors end the stream: the status is the server's (Finish is then not
  // needed).
  absl::StatusOr<recognition::v1::TrackResponse> Send(const recognition::v1::TrackRequest& request);
  // Half-closes and returns how the stream ended.
  absl::Status Finish();

 private:
  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReaderWriter<recognition::v1::TrackRequest,
                                           recognition::v1::TrackResponse>>
      stream_;
  bool started_ = false;  // the first message is sent
  bool finished_ = false;
};

class RecognitionClient {
 public:
  // Talks to `target` (host:port, or any gRPC target string) without TLS. Connects on the first
  // call; a server that is not up makes calls fail at once with UNAVAILABLE.
  explicit RecognitionClient(const std::string& target, ClientOptions options = {});

  RecognitionClient(const RecognitionClient&) = delete;
  RecognitionClient& operator=(const RecognitionClient&) = delete;

  // Each call is thread-safe and carries its own deadline, options.deadline from now.
  absl::StatusOr<recognition::v1::LearnObjectResponse> LearnObject(
      const recognition::v1::LearnObjectRequest& request) const;
  absl::StatusOr<recognition::v1::RecognizeResponse> Recognize(
      const recognition::v1::RecognizeRequest& request) const;
  absl::StatusOr<recognition::v1::EstimatePoseResponse> EstimatePose(
      const recognition::v1::EstimatePoseRequest& request) const;
  absl::StatusOr<recognition::v1::ListObjectsResponse> ListObjects(
      const recognition::v1::ListObjectsRequest& request) const;
  absl::StatusOr<recognition::v1::GetObjectResponse> GetObject(
      const recognition::v1::GetObjectRequest& request) const;
  absl::StatusOr<recognition::v1::DeleteObjectResponse> DeleteObject(
      const recognition::v1::DeleteObjectRequest& request) const;
  absl::StatusOr<recognition::v1::CalibrateHandEyeResponse> CalibrateHandEye(
      const recognition::v1::CalibrateHandEyeRequest& request) const;

  // Opens a TrackStream. It has no deadline: it lasts until Finish or the server ends it.
  std::unique_ptr<TrackStreamCall> OpenTrackStream() const;

  // Asks the server's standard grpc.health.v1 service: true when it serves (its store is open),
  // false while it starts or drains.
  absl::StatusOr<bool> Serving() const;

 private:
  // Runs one unary call of the stub.
  template <typename Response, typename Request, typename Method>
  absl::StatusOr<Response> Call(Method method, const Request& request) const;

  const ClientOptions options_;
  const std::shared_ptr<grpc::Channel> channel_;
  const std::unique_ptr<recognition::v1::Recognition::Stub> stub_;
};

}  // namespace client

#endif  // RECOGNITION_CLIENT_RECOGNITION_CLIENT_H_
