#include "core/io/fixed_format.h"

#include <cstdint>
#include <limits>

#include "gtest/gtest.h"

namespace mocap::io {
namespace {

TEST(FormatFixed, PrintsFixedDecimalsAndNoNegativeZero) {
  EXPECT_EQ(FormatFixed(0.0254 / 0.45, 6), "0.056444");  // 0.0564444...
  EXPECT_EQ(FormatFixed(-1.5, 6), "-1.500000");
  EXPECT_EQ(FormatFixed(1.5, 2), "1.50");
  EXPECT_EQ(FormatFixed(0.0000005, 6), "0.000000");  // 5e-7 is just below ...0005 in binary
  EXPECT_EQ(FormatFixed(-0.0, 6), "0.000000");
  EXPECT_EQ(FormatFixed(-1e-9, 6), "0.000000");
  EXPECT_EQ(FormatFixed(-1e-9, 0), "0");
  EXPECT_EQ(FormatFixed(std::numeric_limits<double>::quiet_NaN(), 6), "nan");
  EXPECT_EQ(FormatFixed(-std::numeric_limits<double>::infinity(), 6), "-inf");
}

TEST(FormatSecondsFromUs, IsExactForEveryMicrosecond) {
  EXPECT_EQ(FormatSecondsFromUs(0), "0.000000");
  EXPECT_EQ(FormatSecondsFromUs(8333), "0.008333");
  EXPECT_EQ(FormatSecondsFromUs(-8333), "-0.008333");
  EXPECT_EQ(FormatSecondsFromUs(67954000), "67.954000");
  // 2^63 µs = 9223372036854.775808 s.
  EXPECT_EQ(FormatSecondsFromUs(std::numeric_limits<int64_t>::min()), "-9223372036854.775808");
}

}  // namespace
}  // namespace mocap::io
