// Probes for tests: grpc.health.v1 Check and grpc.reflection.v1alpha
// ListServices through the generic stub (Debian ships no generated code for
// them), and a plain HTTP GET for the metrics endpoint. Messages are encoded
// and decoded by hand from the public .proto definitions:
//   HealthCheckRequest { string service = 1; }  -> 0x0A len bytes
//   HealthCheckResponse { ServingStatus status = 1; }  SERVING = 1, NOT_SERVING = 2
//   ServerReflectionRequest { string host = 1; string list_services = 7; }
//   ServerReflectionResponse { ListServiceResponse list_services_response = 6; }
//   ListServiceResponse { repeated ServiceResponse service = 1; }  ServiceResponse { string name =
//   1; }
//
//   absl::StatusOr<int> serving = HealthCheck(channel, "");   // 1 = SERVING
#ifndef MOCAP_TESTS_SERVER_GRPC_PROBE_H_
#define MOCAP_TESTS_SERVER_GRPC_PROBE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "grpcpp/channel.h"

namespace mocap::testing {

inline constexpr int kServing = 1;
inline constexpr int kNotServing = 2;

// The ServingStatus number for service ("" = the whole server), or the call's error.
absl::StatusOr<int> HealthCheck(const std::shared_ptr<grpc::Channel>& channel,
                                const std::string& service);

// The service names the reflection service lists.
absl::StatusOr<std::vector<std::string>> ListServices(
    const std::shared_ptr<grpc::Channel>& channel);

// GET path from 127.0.0.1:port; the whole response (status line, headers, body).
absl::StatusOr<std::string> HttpGet(int port, const std::string& path);

}  // namespace mocap::testing

#endif  // MOCAP_TESTS_SERVER_GRPC_PROBE_H_
