#include "server/server.h"

#include <utility>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/resource_quota.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/server_builder.h>

#include "absl/strings/str_cat.h"

namespace server {

namespace {
// Threads beyond the heavy calls' for light calls (list, get, delete, health, reflection).
constexpr int kLightThreads = 4;
}  // namespace

absl::StatusOr<std::unique_ptr<RecognitionServer>> RecognitionServer::Start(
    const ServerOptions& options) {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  auto service = std::make_unique<RecognitionService>(options.service);

  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(options.address, grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(service.get());
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
  const AdmissionGate& gate = service->gate();
  const int threads = options.threads > 0
                          ? options.threads
                          : gate.max_concurrent() + gate.max_queue() + kLightThreads;
  grpc::ResourceQuota quota("recognition-server");
  quota.SetMaxThreads(threads);
  builder.SetResourceQuota(quota);

  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (server == nullptr || port == 0) {
    return absl::UnavailableError(absl::StrCat("cannot listen on ", options.address));
  }
  std::unique_ptr<RecognitionServer> result(
      new RecognitionServer(std::move(service), std::move(server), port));
  // The default health service starts SERVING; there is no earlier hook than this, so a probe
  // racing the first microseconds after BuildAndStart may see SERVING while the store is still
  // closed.
  result->SetServing(false);
  return result;
}

RecognitionServer::RecognitionServer(std::unique_ptr<RecognitionService> service,
                                     std::unique_ptr<grpc::Server> server, int port)
    : service_(std::move(service)), server_(std::move(server)), port_(port) {}

RecognitionServer::~RecognitionServer() { Shutdown(std::chrono::system_clock::now()); }

void RecognitionServer::AttachStore(std::shared_ptr<store::ModelStore> store) {
  service_->AttachStore(std::move(store));
  SetServing(true);
}

void RecognitionServer::Shutdown(std::chrono::system_clock::time_point deadline) {
  if (shut_down_) return;
  shut_down_ = true;
  SetServing(false);
  server_->Shutdown(deadline);
  server_->Wait();
}

void RecognitionServer::SetServing(bool serving) {
  grpc::HealthCheckServiceInterface* health = server_->GetHealthCheckService();
  if (health == nullptr) return;
  // The named service and the server as a whole ("") say the same.
  health->SetServingStatus(std::string(recognition::v1::Recognition::service_full_name()), serving);
  health->SetServingStatus(serving);
}

}  // namespace server
