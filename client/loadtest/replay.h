// Replay: how the load generator's stations replay one recording, looping.
//
// Station s starts at frame `offset` (offset = s·K/N for N stations and K
// frames, so they do not send the same pose at the same time) and sends its
// sequence-th frame (1-based) at the capture time offset
//
//   t(sequence) = c[(offset + sequence − 1) mod K] + loop · period − c[offset],
//   loop = ⌊(offset + sequence − 1) / K⌋,   period = c[K−1] − c[0] + step,
//
// c the recording's capture times and step their mean spacing: the capture
// times keep increasing across loops.
//
//   const Replay replay(recording);
//   int64_t at_us = replay.OffsetUs(/*offset=*/5, /*sequence=*/1);   // 0
//   replay.Fill(5, 1, frame);   // recording.frames[5]'s joints, capture time c[5]
#ifndef MOCAP_CLIENT_LOADTEST_REPLAY_H_
#define MOCAP_CLIENT_LOADTEST_REPLAY_H_

#include <cstdint>

#include "core/motion/motion.h"

namespace mocap::loadtest {

class Replay final {
 public:
  // recording must hold at least one frame and outlive the Replay.
  explicit Replay(const motion::Recording& recording);

  int frame_count() const { return recording_.frame_count(); }
  // Capture time of the station's sequence-th frame, relative to its first one, µs.
  int64_t OffsetUs(int offset, uint64_t sequence) const;
  // The frame to send, its capture time continuing across loops.
  void Fill(int offset, uint64_t sequence, motion::Frame& out) const;

 private:
  const motion::Recording& recording_;
  int64_t period_us_ = 0;
};

}  // namespace mocap::loadtest

#endif  // MOCAP_CLIENT_LOADTEST_REPLAY_H_
