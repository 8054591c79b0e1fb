// The nominal rate of a recording whose capture times are irregular: the
// reciprocal of the median interval between consecutive frames,
//
//   rate = 1 / median_k (t_{k+1} − t_k),
//
// which a few dropped or late frames do not move (a mean would).
//
//   std::vector<motion::Frame> frames = ...;   // times 0, 60000, 130000, 190000 µs
//   double rate_hz = MedianRateHz(frames);     // 1 / 0.060 s = 16.67 Hz
#ifndef MOCAP_CORE_IO_MEDIAN_RATE_H_
#define MOCAP_CORE_IO_MEDIAN_RATE_H_

#include <vector>

#include "core/motion/motion.h"

namespace mocap::io {

// 1 / median Δt in Hz, from the frames' capture times; 0 for fewer than two
// frames or a non-positive median. For an even count of intervals the median
// is the mean of the two middle ones.
double MedianRateHz(const std::vector<motion::Frame>& frames);

}  // namespace mocap::io

#endif  // MOCAP_CORE_IO_MEDIAN_RATE_H_
