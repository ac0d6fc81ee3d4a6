// The one place absl::Status becomes grpc::Status.
#ifndef RECOGNITION_SERVER_GRPC_STATUS_H_
#define RECOGNITION_SERVER_GRPC_STATUS_H_

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace server {

// Same code (both follow google.rpc.Code), same message. Codes outside the canonical set become
// UNKNOWN.
grpc::Status ToGrpcStatus(const absl::Status& status);

}  // namespace server

#endif  // RECOGNITION_SERVER_GRPC_STATUS_H_
