#include "core/io/median_rate.h"

#include <vector>

#include "gtest/gtest.h"

namespace mocap::io {
namespace {

std::vector<motion::Frame> FramesAt(const std::vector<int64_t>& times_us) {
  std::vector<motion::Frame> frames;
  for (int64_t t : times_us) frames.push_back(motion::Frame::Zero(1, t));
  return frames;
}

TEST(MedianRateHz, IgnoresALateFrame) {
  // Intervals 60, 70, 60 ms: median 60 ms -> 16.67 Hz (the mean, 63.3 ms, would give 15.8).
  EXPECT_DOUBLE_EQ(MedianRateHz(FramesAt({0, 60000, 130000, 190000})), 1e6 / 60000.0);
}

TEST(MedianRateHz, AveragesTheMiddlePairForAnEvenCount) {
  // Intervals 10, 30, 20, 40 µs: sorted 10 20 30 40, median (20 + 30) / 2 = 25 µs.
  EXPECT_DOUBLE_EQ(MedianRateHz(FramesAt({0, 10, 40, 60, 100})), 1e6 / 25.0);
}

TEST(MedianRateHz, IsZeroWithoutAnInterval) {
  EXPECT_EQ(MedianRateHz(FramesAt({})), 0.0);
  EXPECT_EQ(MedianRateHz(FramesAt({5})), 0.0);
  EXPECT_EQ(MedianRateHz(FramesAt({5, 5})), 0.0);  // median Δt 0: no rate
}

}  // namespace
}  // namespace mocap::io
