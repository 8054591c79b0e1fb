#include "client/loadtest/replay.h"

#include <algorithm>

namespace mocap::loadtest {

Replay::Replay(const motion::Recording& recording) : recording_(recording) {
  const auto& frames = recording.frames;
  const int64_t step_us =
      frames.size() > 1 ? (frames.back().capture_time_us - frames.front().capture_time_us) /
                              static_cast<int64_t>(frames.size() - 1)
                        : static_cast<int64_t>(1e6 / std::max(1.0, recording.nominal_rate_hz));
  period_us_ = frames.back().capture_time_us - frames.front().capture_time_us + step_us;
}

int64_t Replay::OffsetUs(int offset, uint64_t sequence) const {
  const int64_t n = static_cast<int64_t>(offset) + static_cast<int64_t>(sequence) - 1;
  const int64_t k = n % frame_count();
  const int64_t loop = n / frame_count();
  return recording_.frames[k].capture_time_us + loop * period_us_ -
         recording_.frames[offset].capture_time_us;
}

void Replay::Fill(int offset, uint64_t sequence, motion::Frame& out) const {
  const int64_t n = static_cast<int64_t>(offset) + static_cast<int64_t>(sequence) - 1;
  const motion::Frame& source = recording_.frames[n % frame_count()];
  out.positions_m = source.positions_m;
  out.confidence = source.confidence;
  out.capture_time_us = recording_.frames[offset].capture_time_us + OffsetUs(offset, sequence);
}

}  // namespace mocap::loadtest
