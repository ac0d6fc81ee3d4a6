// A running gRPC server for the recognition service, with health and reflection: what main() runs
// and what tests and benchmarks host in-process.
#ifndef RECOGNITION_SERVER_SERVER_H_
#define RECOGNITION_SERVER_SERVER_H_

#include <chrono>
#include <memory>
#include <string>

#include <grpcpp/server.h>

#include "absl/status/statusor.h"
#include "server/recognition_service.h"
#include "store/model_store.h"

namespace server {

struct ServerOptions {
  // host:port; port 0 picks a free one (see RecognitionServer::port()).
  std::string address = "0.0.0.0:50051";
  // Largest message received or sent.
  int max_message_bytes = 64 << 20;
  // Most gRPC worker threads; 0 means enough for every admitted and queued heavy call plus a few
  // light ones, so listing and health never wait behind recognition.
  int threads = 0;
  ServiceOptions service;
};

class RecognitionServer {
 public:
  // Listens on options.address. Health reports NOT_SERVING and catalogue calls answer UNAVAILABLE
  // until AttachStore. UNAVAILABLE if the address cannot be bound.
  static absl::StatusOr<std::unique_ptr<RecognitionServer>> Start(const ServerOptions& options);

  // Shuts down at once if Shutdown was not called.
  ~RecognitionServer();

  RecognitionServer(const RecognitionServer&) = delete;
  RecognitionServer& operator=(const RecognitionServer&) = delete;

  // The bound port.
  int port() const { return port_; }

  // Hands the service its store and reports SERVING.
  void AttachStore(std::shared_ptr<store::ModelStore> store);

  // Stops accepting calls, lets running ones finish until `deadline`, cancels the rest and waits
  // for them. Idempotent.
  void Shutdown(std::chrono::system_clock::time_point deadline);

  RecognitionService& service() { return *service_; }

 private:
  RecognitionServer(std::unique_ptr<RecognitionService> service,
                    std::unique_ptr<grpc::Server> server, int port);
  void SetServing(bool serving);

  const std::unique_ptr<RecognitionService> service_;
  const std::unique_ptr<grpc::Server> server_;
  const int port_;
  bool shut_down_ = false;
};

}  // namespace server

#endif  // RECOGNITION_SERVER_SERVER_H_
