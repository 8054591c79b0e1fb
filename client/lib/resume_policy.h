// ResumePolicy: when a client tries again to open a session whose stream
// broke, and when it gives up. ResumingSession and the load generator
// (client/loadtest/) both follow it.
//
// Attempt 0 of a break is made at once; attempt n ≥ 1 waits
//
//   wait_n = min(max_backoff_s, initial_backoff_s · 2ⁿ⁻¹) · (1 − jitter · U),  U ~ U[0, 1)
//
// (bounded exponential backoff with jitter, U drawn from the caller's seeded
// engine), and after max_attempts attempts the break is final. Only a stream
// that ended with a retryable code (IsRetryable) is worth another attempt.
//
//   ResumePolicy policy;                       // 20 attempts, 0.05 s doubling to 2 s, jitter 0.5
//   std::mt19937_64 rng(seed);
//   for (int attempt = 0; attempt < policy.max_attempts; ++attempt) {
//     std::this_thread::sleep_for(std::chrono::duration<double>(policy.WaitS(attempt, rng)));
//     ...
//   }
#ifndef MOCAP_CLIENT_LIB_RESUME_POLICY_H_
#define MOCAP_CLIENT_LIB_RESUME_POLICY_H_

#include <random>

#include "absl/status/status.h"

namespace mocap::client {

struct ResumePolicy {
  int max_attempts = 20;            // attempts per break before giving up, ≥ 1
  double initial_backoff_s = 0.05;  // wait before the second attempt, seconds, > 0
  double max_backoff_s = 2.0;       // cap of the doubling wait, seconds, ≥ initial_backoff_s
  double jitter = 0.5;              // fraction of each wait drawn away at random, in [0, 1]

  // INVALID_ARGUMENT naming the field.
  absl::Status Validate() const;

  // The wait before attempt `attempt` (0-based) of a break for the draw
  // unit in [0, 1): 0 for attempt 0, wait_n of the header for n ≥ 1.
  double WaitS(int attempt, double unit) const;
  // The same with U drawn from rng; attempt 0 draws nothing.
  double WaitS(int attempt, std::mt19937_64& rng) const;
};

// Whether a stream that ended with this code is worth resuming elsewhere:
// UNAVAILABLE, ABORTED, UNKNOWN, INTERNAL, CANCELLED (the server was killed
// or drained, the connection was cut).
bool IsRetryable(absl::StatusCode code);

}  // namespace mocap::client

#endif  // MOCAP_CLIENT_LIB_RESUME_POLICY_H_
