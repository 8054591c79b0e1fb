// The load generator: many simulated capture stations against
// mocap-refine-server on this machine, to size a deployment (what
// `mocap-refine loadtest` runs).
//
// RunLoad opens config.sessions sessions over config.ramp_s, each replaying
// the recording from its own offset (replay.h) and sending every frame at its
// intended time for config.duration_s after the ramp (open loop: latency runs
// from the intended send time to the result), on config.sender_threads event
// loops (event_loop.h); a broken session resumes on the same or the next
// server as config.resume says. It returns when every session has closed,
// with the counts, the latency and, for config.server_pid, the server's CPU
// and RSS over the window after the ramp, and its CPU time per frame
// answered in that window (process_sample.h). FindMax steps the session
// count up to the largest the server sustains (Sustainable).
//
//   Servers servers(connection, {"127.0.0.1:50051"}, kDefaultConnections);
//   LoadConfig config;  config.sessions = 50;  config.duration_s = 10;
//   absl::StatusOr<LoadResult> result = RunLoad(servers, session_options, recording, config);
#ifndef MOCAP_CLIENT_LOADTEST_LOAD_GENERATOR_H_
#define MOCAP_CLIENT_LOADTEST_LOAD_GENERATOR_H_

#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "client/lib/refiner_client.h"
#include "client/loadtest/load_config.h"
#include "client/loadtest/load_result.h"
#include "client/loadtest/servers.h"
#include "core/io/json_writer.h"
#include "core/motion/motion.h"

namespace mocap::loadtest {

// One run. INVALID_ARGUMENT for a config that fails Validate, a recording of
// fewer than 2 frames or no server; every other failure is counted in the
// result (a session refused or never connected is `rejected`, with its code).
absl::StatusOr<LoadResult> RunLoad(Servers& servers, const client::SessionOptions& options,
                                   const motion::Recording& recording, const LoadConfig& config);

struct FindMaxOptions {
  double p99_ms = 10.0;     // the p99 latency bound of a sustained step, ms, > 0
  int max_sessions = 2000;  // stop stepping here, in [1, kMaxSessions]
  double settle_s = 1.0;    // pause between steps for the server to settle, seconds, ≥ 0
};

struct FindMaxResult {
  int max_sustainable_sessions = 0;         // 0 when not even the first step passed
  std::vector<std::pair<int, bool>> steps;  // (sessions, sustained) in the order run
  std::optional<LoadResult> best;           // the result of the largest sustained step
};

// Doubles the session count from config.sessions until a step is not
// Sustainable (or max_sessions is reached), then bisects between the last
// passing and the first failing count until they are within 10 % (of the
// passing count, at least 1). on_step, if set, sees every step as it ends.
absl::StatusOr<FindMaxResult> FindMax(
    Servers& servers, const client::SessionOptions& options, const motion::Recording& recording,
    const LoadConfig& config, const FindMaxOptions& find_max,
    const std::function<void(int sessions, const LoadResult& result, bool sustained)>& on_step =
        nullptr);

// The "find_max" object of the JSON report: p99_ms, max_sustainable_sessions,
// steps [{sessions, sustained}].
void FindMaxJson(io::JsonWriter& json, const FindMaxOptions& find_max, const FindMaxResult& result);

}  // namespace mocap::loadtest

#endif  // MOCAP_CLIENT_LOADTEST_LOAD_GENERATOR_H_
