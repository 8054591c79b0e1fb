// absl::Status <-> grpc::Status: the one place where a core or server status
// becomes what a gRPC client sees, and back.
//
// absl and gRPC share the canonical code numbers (0 OK ... 16
// UNAUTHENTICATED), so the mapping keeps the code and the message; a code
// outside that range becomes UNKNOWN. Status payloads are not sent. A
// message longer than kMaxStatusMessageBytes is cut there (at a UTF-8
// boundary) and ends in "... (N bytes)": messages may quote client input,
// and a trailer above gRPC's metadata limit would turn the status into
// RESOURCE_EXHAUSTED on the client.
//
//   grpc::Status wire_status = ToGrpcStatus(absl::InvalidArgumentError("frame 7: ..."));
//   wire_status.error_code();  // grpc::StatusCode::INVALID_ARGUMENT
//   absl::Status back = FromGrpcStatus(wire_status);
#ifndef MOCAP_PROTO_WIRE_STATUS_CONVERSION_H_
#define MOCAP_PROTO_WIRE_STATUS_CONVERSION_H_

#include <cstddef>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"
#include "grpcpp/support/status.h"

namespace mocap::wire {

inline constexpr size_t kMaxStatusMessageBytes = 1024;

// text cut to at most max_bytes plus a "... (N bytes)" marker, never inside a
// UTF-8 sequence; text itself when it fits.
std::string TruncateForEcho(absl::string_view text, size_t max_bytes);

grpc::Status ToGrpcStatus(const absl::Status& status);
absl::Status FromGrpcStatus(const grpc::Status& status);

}  // namespace mocap::wire

#endif  // MOCAP_PROTO_WIRE_STATUS_CONVERSION_H_
