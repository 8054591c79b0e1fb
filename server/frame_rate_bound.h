// FrameRateBound: what one session's frames may cost per second of wall time
// against its nominal rate, as a token bucket. Tokens accrue at
//   r = factor · nominal_rate_hz   (frames per second)
// up to a capacity of burst_s · nominal_rate_hz frames (at least one), and
// the bucket starts full. A frame is within the bound when a token is there
// (Within) and then takes it (Take); a frame beyond it takes none. So over
// any interval of t seconds from the start, at most
//   capacity + r · t
// frames are within the bound, however fast the client sends. SessionStream
// serves the frames beyond it after every session within its bound
// (WorkerPool::Priority::kLow): nothing is refused or dropped, a client that
// replays a file unpaced gets the same results, later when the server is busy.
//
//   FrameRateBound bound({/*factor=*/1.5, /*burst_s=*/2.0}, /*nominal_rate_hz=*/30.0, absl::Now());
//   if (bound.Within(now)) bound.Take(now);   // else: served after the others
#ifndef MOCAP_SERVER_FRAME_RATE_BOUND_H_
#define MOCAP_SERVER_FRAME_RATE_BOUND_H_

#include "absl/status/status.h"
#include "absl/time/time.h"

namespace mocap::server {

class FrameRateBound final {
 public:
  struct Options {
    // Tokens per second = factor · nominal_rate_hz; 0 = no bound at all.
    double factor = 1.5;
    // Capacity in seconds of the nominal rate: a reconnect's resent
    // backlog, a client catching up after a stall, jitter.
    double burst_s = 2.0;

    // INVALID_ARGUMENT naming the field: factor in {0} ∪ [1, 1000]
    // (below 1 a client at its nominal rate would be over it), burst_s in
    // [0, 3600] seconds.
    absl::Status Validate() const;
  };

  // Copyable value.
  FrameRateBound(Options options, double nominal_rate_hz, absl::Time start);

  // Whether a frame handled at `now` is within the bound. Times before the
  // last one seen count as that one (the clock is not trusted to rise).
  bool Within(absl::Time now);
  // Takes a token (call after Within returned true).
  void Take(absl::Time now);

  double capacity_frames() const { return capacity_; }
  double rate_hz() const { return rate_hz_; }

 private:
  void Refill(absl::Time now);

  double rate_hz_;   // r, tokens per second
  double capacity_;  // frames
  double tokens_;
  absl::Time last_;
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_FRAME_RATE_BOUND_H_
