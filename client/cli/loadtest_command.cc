// mocap-refine loadtest: many capture stations against one mocap-refine-server
// on this machine, to size a deployment.
//
//   mocap-refine loadtest --server 127.0.0.1:50051 --input synthetic:20 --rate 30
//       --sessions 200 --ramp_s 5 --duration_s 30 --method default --server_pid 1234
//       --json load.json
//   mocap-refine loadtest ... --find_max --p99_ms 10     # the largest sustainable count
//
// This file parses the flags, prepares the recording and prints; the load
// generator itself (event loops, stations, replay, /proc sampling, the
// report) is the mocap_loadtest library, client/loadtest/load_generator.h.
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "client/cli/commands.h"
#include "client/cli/evaluation.h"
#include "client/cli/flags.h"
#include "client/cli/recording_flags.h"
#include "client/cli/streaming_flags.h"
#include "client/lib/refiner_client.h"
#include "client/lib/resuming_session.h"  // SplitServers
#include "client/loadtest/load_config.h"
#include "client/loadtest/load_generator.h"
#include "client/loadtest/load_result.h"
#include "client/loadtest/servers.h"
#include "core/io/json_writer.h"
#include "core/io/text_file.h"
#include "core/skeleton/builtin.h"

namespace mocap::cli {
namespace {

using loadtest::kDefaultConnections;
using loadtest::kMaxConnections;
using loadtest::kMaxResumeAttempts;
using loadtest::kMaxSessions;

int Fail(const absl::Status& status) {
  std::fprintf(stderr, "mocap-refine loadtest: %s\n", std::string(status.message()).c_str());
  return status.code() == absl::StatusCode::kInvalidArgument ? 2 : 1;
}

}  // namespace

int RunLoadtest(int argc, char** argv) {
  // As in the server: absl's lock-order checking (on in Debian's build) costs
  // ~3 % of this client's CPU under load, and the lock order here is fixed.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  FlagSet flags("loadtest",
                "Many simulated capture stations against one local mocap-refine-server.");
  AddConnectionFlags(flags);
  flags.Add("input", "SPEC",
            "recording spec: A.asf+M.amc (CMU), FILE.tsv (Kinect v2), synthetic[:S], ...",
            "synthetic:20");
  AddRecordingFlags(flags);
  flags.Add("rate", "HZ", "decimate the recording to this rate (0: native)", "0");
  flags.Add("method", "NAME", "refinement method (the eval names)", "default");
  flags.Add("seed", "N", "the sessions' seed", "1");
  flags.Add("sessions", "N", "concurrent sessions (with --find_max: the first step)", "10");
  flags.Add("ramp_s", "S", "open the sessions evenly over this long", "2");
  flags.Add("duration_s", "S", "then run all of them this long", "10");
  flags.Add("sender_threads", "N",
            "event-loop threads pacing the sends and handling the results (gRPC's epoll "
            "engine has one poller per process: more threads hand completions across)",
            "1");
  flags.Add("connections", "N", "TCP connections per server the sessions spread over",
            absl::StrCat(kDefaultConnections));
  flags.Add("max_reconnects", "N", "attempts to resume a broken session, cycling the servers",
            "20");
  flags.Add("server_pid", "PID", "the local server's process: CPU and RSS from /proc");
  flags.AddSwitch("find_max", "step the session count up to the largest sustainable one");
  flags.Add("p99_ms", "MS", "--find_max: the p99 latency bound", "10");
  flags.Add("max_sessions", "N", "--find_max: stop stepping here", "2000");
  flags.Add("json", "FILE", "the report as JSON");
  flags.AddSwitch("quiet", "no progress line");
  if (absl::Status parsed = flags.Parse(argc, argv); !parsed.ok()) return Fail(parsed);
  if (flags.help_requested()) {
    std::printf("%s", flags.Usage().c_str());
    return 0;
  }
  absl::StatusOr<std::optional<double>> rate = flags.GetDouble("rate");
  absl::StatusOr<std::optional<int64_t>> seed = flags.GetInt("seed");
  absl::StatusOr<std::optional<int64_t>> sessions = flags.GetInt("sessions");
  absl::StatusOr<std::optional<double>> ramp = flags.GetDouble("ramp_s");
  absl::StatusOr<std::optional<double>> duration = flags.GetDouble("duration_s");
  absl::StatusOr<std::optional<int64_t>> threads = flags.GetInt("sender_threads");
  absl::StatusOr<std::optional<int64_t>> pid = flags.GetInt("server_pid");
  absl::StatusOr<std::optional<double>> p99_ms = flags.GetDouble("p99_ms");
  absl::StatusOr<std::optional<int64_t>> max_sessions = flags.GetInt("max_sessions");
  absl::StatusOr<std::optional<int64_t>> max_reconnects = flags.GetInt("max_reconnects");
  absl::StatusOr<std::optional<int64_t>> connections = flags.GetInt("connections");
  for (const absl::Status& s :
       {rate.status(), seed.status(), sessions.status(), ramp.status(), duration.status(),
        threads.status(), pid.status(), p99_ms.status(), max_sessions.status(),
        max_reconnects.status(), connections.status()}) {
    if (!s.ok()) return Fail(s);
  }
  loadtest::LoadConfig config;
  config.sessions = static_cast<int>(sessions->value_or(10));
  config.ramp_s = ramp->value_or(2.0);
  config.duration_s = duration->value_or(10.0);
  config.sender_threads = static_cast<int>(threads->value_or(1));
  config.resume.max_attempts = static_cast<int>(max_reconnects->value_or(20));
  if (connections->value_or(kDefaultConnections) < 1 ||
      connections->value_or(kDefaultConnections) > kMaxConnections) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--connections: must be in [1, ", kMaxConnections, "]")));
  }
  if (config.resume.max_attempts < 1 || config.resume.max_attempts > kMaxResumeAttempts) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--max_reconnects: must be in [1, ", kMaxResumeAttempts, "]")));
  }
  config.server_pid = pid->value_or(0);
  config.progress = !flags.Switch("quiet");
  const int max_count = static_cast<int>(max_sessions->value_or(2000));
  if (max_count < 1 || max_count > kMaxSessions) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--max_sessions: must be in [1, ", kMaxSessions, "]")));
  }
  // The other fields are named as their flags.
  if (absl::Status valid = config.Validate(); !valid.ok()) {
    return Fail(absl::InvalidArgumentError(absl::StrCat("--", valid.message())));
  }
  absl::StatusOr<pipeline::MethodChoice> method = pipeline::ParseMethodName(*flags.Get("method"));
  if (!method.ok()) return Fail(method.status());
  absl::StatusOr<client::ConnectionOptions> connection = ConnectionFromFlags(flags);
  if (!connection.ok()) return Fail(connection.status());
  const std::vector<std::string> addresses = client::SplitServers(connection->server);
  if (addresses.empty()) return Fail(absl::InvalidArgumentError("--server: no server given"));
  for (const std::string& address : addresses) {
    if (absl::Status loopback = loadtest::CheckLoopback(address); !loopback.ok())
      return Fail(loopback);
  }

  EvalSetup setup;
  setup.inputs = {*flags.Get("input")};
  setup.rate_hz = rate->value_or(0.0);
  setup.seed = static_cast<uint64_t>(seed->value_or(1));
  absl::StatusOr<io::LoadOptions> load = ReadRecordingFlags(flags);
  if (!load.ok()) return Fail(load.status());
  setup.load = *std::move(load);
  absl::StatusOr<std::vector<EvalCase>> cases = PrepareCases(setup);
  if (!cases.ok()) return Fail(cases.status());
  const EvalCase& input = cases->front();
  const motion::Recording& recording = input.noisy;
  if (!skeleton::BuiltIn(recording.skeleton.name()).ok() || recording.frame_count() < 2) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat(input.spec, ": needs a built-in skeleton (has '", recording.skeleton.name(),
                     "') and at least 2 frames")));
  }
  const client::SessionOptions options = SessionOptionsFor(input, *method, setup.seed, 0);

  // Sessions start on the first server; the others take over after a break.
  loadtest::Servers servers(*connection, addresses,
                            static_cast<int>(connections->value_or(kDefaultConnections)));
  if (absl::StatusOr<client::RefinerClient*> first =
          servers.Get(0, 0, connection->connect_timeout_s);
      !first.ok()) {
    return Fail(first.status());
  }

  std::printf("loadtest of %s: %s (%s, %d frames, %.6g Hz), method %s\n",
              connection->server.c_str(), input.spec.c_str(), recording.skeleton.name().c_str(),
              recording.frame_count(), recording.nominal_rate_hz,
              pipeline::MethodName(*method).c_str());

  io::JsonWriter json;
  json.BeginObject();
  json.Key("input").String(input.spec);
  json.Key("skeleton").String(recording.skeleton.name());
  json.Key("rate_hz").Number(recording.nominal_rate_hz);
  json.Key("method").String(pipeline::MethodName(*method));
  json.Key("ramp_s").Number(config.ramp_s);
  json.Key("duration_s").Number(config.duration_s);

  if (!flags.Switch("find_max")) {
    absl::StatusOr<loadtest::LoadResult> result =
        loadtest::RunLoad(servers, options, recording, config);
    if (!result.ok()) return Fail(result.status());
    std::printf("%d sessions, ramp %.3g s, then %.3g s:\n", config.sessions, config.ramp_s,
                config.duration_s);
    loadtest::PrintResult(*result);
    loadtest::ResultJson(json, *result);
  } else {
    loadtest::FindMaxOptions find_max;
    find_max.p99_ms = p99_ms->value_or(10.0);
    find_max.max_sessions = max_count;
    absl::StatusOr<loadtest::FindMaxResult> found = loadtest::FindMax(
        servers, options, recording, config, find_max,
        [](int count, const loadtest::LoadResult& result, bool ok) {
          std::printf("step: %d sessions: %s (p99 %.2f ms, lost %lld, rejected %d)\n", count,
                      ok ? "sustained" : "not sustained", result.LatencyP(99),
                      static_cast<long long>(result.lost), result.rejected);
          std::fflush(stdout);
        });
    if (!found.ok()) return Fail(found.status());
    std::printf("largest sustainable: %d sessions (p99 <= %.3g ms, no frame lost)\n",
                found->max_sustainable_sessions, find_max.p99_ms);
    if (found->best) loadtest::PrintResult(*found->best);
    loadtest::FindMaxJson(json, find_max, *found);
    if (found->best) loadtest::ResultJson(json, *found->best);
  }
  json.EndObject();
  if (flags.Has("json")) {
    if (absl::Status written = io::WriteTextFile(*flags.Get("json"), json.Take() + "\n");
        !written.ok())
      return Fail(written);
  }
  return 0;
}

}  // namespace mocap::cli
