#include "client/cli/streaming_flags.h"

#include <fstream>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "client/lib/resuming_session.h"

namespace mocap::cli {

void AddConnectionFlags(FlagSet& flags) {
  flags.Add("server", "HOST:PORT", "the mocap-refine-server to stream to", "127.0.0.1:50051");
  flags.Add("token_file", "FILE", "file whose first line is the bearer token");
  flags.Add("tls_ca", "FILE", "PEM CA of the server certificate (enables TLS)");
  flags.Add("tls_cert", "FILE", "PEM client certificate (mutual TLS)");
  flags.Add("tls_key", "FILE", "PEM client private key (mutual TLS)");
  flags.Add("tls_server_name", "NAME", "name to expect on the server certificate");
  flags.Add("connect_timeout_s", "S",
            "give up reaching a server (every one of a --server list) after this long", "10");
}

absl::StatusOr<client::ConnectionOptions> ConnectionFromFlags(const FlagSet& flags) {
  absl::StatusOr<std::optional<double>> connect_timeout = flags.GetDouble("connect_timeout_s");
  if (!connect_timeout.ok()) return connect_timeout.status();
  client::ConnectionOptions connection;
  connection.server = *flags.Get("server");
  const std::vector<std::string> servers = client::SplitServers(connection.server);
  if (servers.empty()) return absl::InvalidArgumentError("--server: HOST:PORT is needed");
  for (const std::string& server : servers) {
    if (absl::Status address = client::CheckServerAddress(server); !address.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("--", address.message()));
    }
  }
  if (!(connection.connect_timeout_s > 0.0)) {
    return absl::InvalidArgumentError("--connect_timeout_s: must be a positive number of seconds");
  }
  connection.connect_timeout_s = connect_timeout->value_or(10.0);
  if (flags.Has("token_file")) {
    absl::StatusOr<std::string> token = ReadToken(*flags.Get("token_file"));
    if (!token.ok()) return token.status();
    connection.token = *token;
  }
  connection.tls_ca_file = flags.Get("tls_ca").value_or("");
  connection.tls_cert_file = flags.Get("tls_cert").value_or("");
  connection.tls_key_file = flags.Get("tls_key").value_or("");
  connection.tls_server_name = flags.Get("tls_server_name").value_or("");
  return connection;
}

absl::StatusOr<std::string> ReadToken(const std::string& path) {
  std::ifstream file(path);
  if (!file) return absl::NotFoundError(absl::StrCat("--token_file: cannot read '", path, "'"));
  std::string line;
  while (std::getline(file, line)) {
    const absl::string_view token = absl::StripAsciiWhitespace(line);
    if (!token.empty() && token.front() != '#') return std::string(token);
  }
  return absl::InvalidArgumentError(absl::StrCat("--token_file: '", path, "' holds no token"));
}

client::SessionOptions SessionOptionsFor(const EvalCase& input,
                                         const pipeline::MethodChoice& method, uint64_t seed,
                                         int lag_ms) {
  const motion::Recording& noisy = input.noisy;
  client::SessionOptions options;
  options.skeleton = noisy.skeleton.name();
  options.refiner.method = method.method;
  options.refiner.bone_lengths = method.bone_lengths;
  options.refiner.seed = seed;
  options.refiner.nominal_rate_hz = noisy.nominal_rate_hz > 0 ? noisy.nominal_rate_hz : 30.0;
  options.refiner.lag_ms = lag_ms;
  if (method.bone_lengths == pipeline::BoneLengthSource::kGiven) {
    options.refiner.reference_bone_lengths_m.assign(
        input.true_bone_lengths_m.data(),
        input.true_bone_lengths_m.data() + input.true_bone_lengths_m.size());
  }
  return options;
}

}  // namespace mocap::cli
