// LoadConfig: what one run of the load generator does (how many simulated
// capture stations, how they ramp up, how long they send, how a broken
// session is resumed) and the bounds every run stays within.
//
// Session i of N opens at ramp_s·i/N after the start and sends until
// ramp_s + duration_s; a run never has more than kMaxSessions sessions nor
// lasts more than 2·kMaxDurationS, and only targets servers on this machine
// (CheckLoopback).
//
//   LoadConfig config;
//   config.sessions = 200;  config.ramp_s = 5;  config.duration_s = 30;
//   if (absl::Status valid = config.Validate(); !valid.ok()) return valid;
#ifndef MOCAP_CLIENT_LOADTEST_LOAD_CONFIG_H_
#define MOCAP_CLIENT_LOADTEST_LOAD_CONFIG_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "client/lib/resume_policy.h"

namespace mocap::loadtest {

inline constexpr int kMaxSessions = 5000;        // sessions per run (and per --find_max step)
inline constexpr double kMaxDurationS = 3600.0;  // duration_s and ramp_s, each, seconds
inline constexpr int kMaxSenderThreads = 64;     // event loops
inline constexpr int kMaxConnections = 1024;     // TCP connections per server
inline constexpr int kMaxResumeAttempts = 1000;  // resume.max_attempts
// Connections per server: 32 carried 500 sessions on the 2-core machine with
// the least CPU on both sides and the lowest p99 of 16/32/64/128
// (docs/benchmarks.md, "Connections, fourth wave").
inline constexpr int kDefaultConnections = 32;

struct LoadConfig {
  int sessions = 10;         // concurrent simulated stations, in [1, kMaxSessions]
  double ramp_s = 2.0;       // the sessions open evenly over this long, seconds, [0, kMaxDurationS]
  double duration_s = 10.0;  // then all of them send this long, seconds, (0, kMaxDurationS]
  int sender_threads = 1;    // event loops, in [1, kMaxSenderThreads]
  int64_t server_pid = 0;    // the server's process for CPU and RSS from /proc; ≤ 0 = none
  bool progress = true;      // a progress line on stderr about once a second
  // How a broken session is resumed: attempts per break (cycling through the
  // servers, ≤ kMaxResumeAttempts) and the backoff between them.
  client::ResumePolicy resume;

  // INVALID_ARGUMENT naming the field and its range.
  absl::Status Validate() const;
};

// OK for a server on this machine (127.x, localhost, [::1], also as ipv4:/ipv6:
// URIs), INVALID_ARGUMENT naming it otherwise: the load must not leave the
// machine.
absl::Status CheckLoopback(const std::string& server);

}  // namespace mocap::loadtest

#endif  // MOCAP_CLIENT_LOADTEST_LOAD_CONFIG_H_
