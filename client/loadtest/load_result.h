// LoadResult: what one run of the load generator measured, and the report of
// it (the text `mocap-refine loadtest` prints and the JSON of --json).
//
//   frames_lost     = frames_sent − frames_received (each sequence counted once)
//   throughput_fps  = frames_received / (last session ended − start)
//   offered_fps     = sessions_admitted · the recording's rate
//   latency_ms      = result arrival − the frame's intended send time
//   server_cpu_us_per_frame = the server's CPU time (user + system) over the
//                     measured window / the results that arrived in it
//
//   LoadResult result = *RunLoad(servers, options, recording, config);
//   PrintResult(result);                 // the text report on stdout
//   JsonWriter json;  json.BeginObject();  ResultJson(json, result);  json.EndObject();
#ifndef MOCAP_CLIENT_LOADTEST_LOAD_RESULT_H_
#define MOCAP_CLIENT_LOADTEST_LOAD_RESULT_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/io/json_writer.h"

namespace mocap::loadtest {

struct LoadResult {
  int sessions = 0;  // stations simulated
  int admitted = 0;  // whose first open succeeded
  int rejected = 0;  // whose first open the server refused or that never connected
  int64_t sent = 0;  // frames due (sent, or resent after a break)
  int64_t received = 0;
  int64_t lost = 0;        // sent − received
  int64_t unexpected = 0;  // results for sequences never sent
  int reconnects = 0;      // successful resumes
  double throughput_fps = 0.0;
  double offered_fps = 0.0;                 // what the stations meant to send
  std::vector<double> latency_ms;           // sorted
  std::vector<double> processing_us;        // sorted, the server's time per frame
  std::map<std::string, int> status_codes;  // each session's final status
  std::optional<double> server_cpu_percent;
  // The server's CPU µs per frame answered in the same window (nullopt
  // without a server_pid, or when no result arrived in the window).
  std::optional<double> server_cpu_us_per_frame;
  std::optional<double> server_rss_mb;
  std::optional<double> client_cpu_percent;  // this process, same window as the server's

  // Nearest-rank percentile of latency_ms (NaN when empty).
  double LatencyP(double p) const;
};

// The text report on stdout (indented lines: sessions, frames, latency, ...).
void PrintResult(const LoadResult& result);

// The result's keys into the open JSON object: sessions, sessions_admitted,
// sessions_rejected, frames_sent, frames_received, frames_lost,
// frames_unexpected, reconnects, latency_ms {p50, p90, p99, p999, max},
// throughput_fps, offered_fps, server_processing_us {p50, p99},
// status_codes {CODE: count}, server_cpu_percent, server_rss_mb,
// client_cpu_percent (null when not measured), then
// server_cpu_us_per_frame, which is left out when not measured (no
// server_pid): a missing key, not a null.
void ResultJson(io::JsonWriter& json, const LoadResult& result);

// A step of --find_max passes when every session was admitted and ended OK,
// no frame was lost or unexpected, and the p99 latency is within p99_ms.
bool Sustainable(const LoadResult& result, double p99_ms);

}  // namespace mocap::loadtest

#endif  // MOCAP_CLIENT_LOADTEST_LOAD_RESULT_H_
