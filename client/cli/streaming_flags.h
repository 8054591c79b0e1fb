// What the subcommands that talk to mocap-refine-server (stream, loadtest)
// share: the connection flags (server, token, TLS, timeout) and how they
// become client::ConnectionOptions, the SessionOptions for a recording and a
// method (the latency statistics they print: client/loadtest/latency_stats.h).
//
//   FlagSet flags("stream", "...");
//   AddConnectionFlags(flags);
//   absl::StatusOr<client::ConnectionOptions> connection = ConnectionFromFlags(flags);
//   client::SessionOptions session = SessionOptionsFor(input, method, /*seed=*/1, /*lag_ms=*/0);
#ifndef MOCAP_CLIENT_CLI_STREAMING_FLAGS_H_
#define MOCAP_CLIENT_CLI_STREAMING_FLAGS_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/cli/evaluation.h"
#include "client/cli/flags.h"
#include "client/lib/refiner_client.h"
#include "client/loadtest/latency_stats.h"
#include "core/pipeline/refiner.h"

namespace mocap::cli {

// --server, --token_file, --tls_ca, --tls_cert, --tls_key, --tls_server_name,
// --connect_timeout_s.
void AddConnectionFlags(FlagSet& flags);

// The options those flags name (the token read from --token_file).
absl::StatusOr<client::ConnectionOptions> ConnectionFromFlags(const FlagSet& flags);

// The first line of `path` that is neither empty nor a '#' comment.
absl::StatusOr<std::string> ReadToken(const std::string& path);

// A session for `input`'s skeleton and rate with this method and seed; "_ref"
// methods get the clean recording's bone lengths, as in `eval`.
client::SessionOptions SessionOptionsFor(const EvalCase& input,
                                         const pipeline::MethodChoice& method, uint64_t seed,
                                         int lag_ms);

}  // namespace mocap::cli

#endif  // MOCAP_CLIENT_CLI_STREAMING_FLAGS_H_
