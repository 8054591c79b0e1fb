#include "core/io/median_rate.h"

#include <algorithm>
#include <cstdint>

namespace mocap::io {

double MedianRateHz(const std::vector<motion::Frame>& frames) {
  if (frames.size() < 2) return 0.0;
  std::vector<int64_t> intervals_us;
  intervals_us.reserve(frames.size() - 1);
  for (size_t k = 1; k < frames.size(); ++k) {
    intervals_us.push_back(frames[k].capture_time_us - frames[k - 1].capture_time_us);
  }
  const size_t middle = intervals_us.size() / 2;
  std::nth_element(intervals_us.begin(), intervals_us.begin() + middle, intervals_us.end());
  double median_us = static_cast<double>(intervals_us[middle]);
  if (intervals_us.size() % 2 == 0) {
    const int64_t below = *std::max_element(intervals_us.begin(), intervals_us.begin() + middle);
    median_us = 0.5 * (median_us + static_cast<double>(below));
  }
  return median_us > 0.0 ? 1e6 / median_us : 0.0;
}

}  // namespace mocap::io
