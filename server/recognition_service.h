// recognition.v1.Recognition over the model store and vision: settles names, versions, the
// catalogue and admission, and hands the rest to the model family the request selects
// (server/model_family.h). No OpenCV in this header.
#ifndef RECOGNITION_SERVER_RECOGNITION_SERVICE_H_
#define RECOGNITION_SERVER_RECOGNITION_SERVICE_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "recognition/v1/recognition.grpc.pb.h"
#include "server/admission_gate.h"
#include "server/model_family.h"
#include "store/model_store.h"

namespace server {

struct ServiceOptions {
  // Inputs beyond these (decoded image pixels, cloud points) are INVALID_ARGUMENT.
  InputLimits limits;
  // Decoded models and catalogue indexes kept in memory.
  size_t cache_bytes = size_t{256} << 20;
  // Heavy calls (LearnObject, Recognize) running at once (0: one per hardware thread) and waiting.
  int max_concurrent = 0;
  int max_queue = 16;
  // If set, used instead of a gate built from the two limits above (tests hold its slots).
  std::shared_ptr<AdmissionGate> gate;
  // One line per call on stderr: method, status, milliseconds.
  bool log_rpcs = true;
};

class RecognitionService final : public recognition::v1::Recognition::Service {
 public:
  explicit RecognitionService(ServiceOptions options);
  ~RecognitionService() override;

  RecognitionService(const RecognitionService&) = delete;
  RecognitionService& operator=(const RecognitionService&) = delete;

  // Gives the service its store. Until then every call that needs it answers UNAVAILABLE, so the
  // server can listen (and report NOT_SERVING) while the store opens. Call once.
  void AttachStore(std::shared_ptr<store::ModelStore> store);

  const AdmissionGate& gate() const { return *gate_; }

  grpc::Status LearnObject(grpc::ServerContext* context,
                           const recognition::v1::LearnObjectRequest* request,
                           recognition::v1::LearnObjectResponse* response) override;
  grpc::Status Recognize(grpc::ServerContext* context,
                         const recognition::v1::RecognizeRequest* request,
                         recognition::v1::RecognizeResponse* response) override;
  grpc::Status EstimatePose(grpc::ServerContext* context,
                            const recognition::v1::EstimatePoseRequest* request,
                            recognition::v1::EstimatePoseResponse* response) override;
  grpc::Status TrackStream(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<recognition::v1::TrackResponse, recognition::v1::TrackRequest>*
          stream) override;
  grpc::Status ListObjects(grpc::ServerContext* context,
                           const recognition::v1::ListObjectsRequest* request,
                           recognition::v1::ListObjectsResponse* response) override;
  grpc::Status GetObject(grpc::ServerContext* context,
                         const recognition::v1::GetObjectRequest* request,
                         recognition::v1::GetObjectResponse* response) override;
  grpc::Status DeleteObject(grpc::ServerContext* context,
                            const recognition::v1::DeleteObjectRequest* request,
                            recognition::v1::DeleteObjectResponse* response) override;
  grpc::Status CalibrateHandEye(grpc::ServerContext* context,
                                const recognition::v1::CalibrateHandEyeRequest* request,
                                recognition::v1::CalibrateHandEyeResponse* response) override;

 private:
  absl::StatusOr<std::shared_ptr<store::ModelStore>> Store() const;

  struct FamilyEntry {
    store::CatalogueEntry entry;
    const ModelFamily* family;
  };
  // Version `requested_version` (0: the latest) of object `object_id` and the family that serves
  // it. NOT_FOUND naming what is missing; UNIMPLEMENTED for a kind no family serves;
  // FAILED_PRECONDITION for a model stored with another method.
  absl::StatusOr<FamilyEntry> Resolve(store::ModelStore& store, const std::string& object_id,
                                      uint32_t requested_version) const;
  // The family of objects of `kind`, or nullptr.
  const ModelFamily* FamilyOfKind(std::string_view kind) const;

  absl::Status Learn(grpc::ServerContext* context,
                     const recognition::v1::LearnObjectRequest& request,
                     recognition::v1::LearnObjectResponse& response);
  absl::Status RecognizeInput(grpc::ServerContext* context,
                              const recognition::v1::RecognizeRequest& request,
                              recognition::v1::RecognizeResponse& response);
  absl::Status Pose(grpc::ServerContext* context,
                    const recognition::v1::EstimatePoseRequest& request,
                    recognition::v1::EstimatePoseResponse& response);
  absl::Status Track(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<recognition::v1::TrackResponse, recognition::v1::TrackRequest>&
          stream);
  absl::Status List(const recognition::v1::ListObjectsRequest& request,
                    recognition::v1::ListObjectsResponse& response);
  absl::Status Get(const recognition::v1::GetObjectRequest& request,
                   recognition::v1::GetObjectResponse& response);
  absl::Status Delete(const recognition::v1::DeleteObjectRequest& request,
                      recognition::v1::DeleteObjectResponse& response);

  const ServiceOptions options_;
  const std::shared_ptr<AdmissionGate> gate_;
  const std::unique_ptr<ModelCache> cache_;
  const std::vector<std::unique_ptr<ModelFamily>> families_;
  mutable std::mutex store_mu_;
  std::shared_ptr<store::ModelStore> store_;  // guarded by store_mu_
};

}  // namespace server

#endif  // RECOGNITION_SERVER_RECOGNITION_SERVICE_H_
