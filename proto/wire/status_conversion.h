// absl::Status <-> grpc::Status: the one place where a core or server status
// becomes what a gRPC client sees, and back.
//
// absl and gRPC share the canonical code numbers (0 OK ... 16
// UNAUTHENTICATED), so the mapping keeps the code and the message; a code
// outside that range becomes UNKNOWN. Status payloads are not sent.
//
//   grpc::Status wire_status = ToGrpcStatus(absl::InvalidArgumentError("frame 7: ..."));
//   wire_status.error_code();  // grpc::StatusCode::INVALID_ARGUMENT
//   absl::Status back = FromGrpcStatus(wire_status);
#ifndef MOCAP_PROTO_WIRE_STATUS_CONVERSION_H_
#define MOCAP_PROTO_WIRE_STATUS_CONVERSION_H_

#include "absl/status/status.h"
#include "grpcpp/support/status.h"

namespace mocap::wire {

grpc::Status ToGrpcStatus(const absl::Status& status);
absl::Status FromGrpcStatus(const grpc::Status& status);

}  // namespace mocap::wire

#endif  // MOCAP_PROTO_WIRE_STATUS_CONVERSION_H_
