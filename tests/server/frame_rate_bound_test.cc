#include "server/frame_rate_bound.h"

#include <limits>
#include <random>

#include "absl/time/time.h"
#include "gtest/gtest.h"

namespace mocap::server {
namespace {

const absl::Time kStart = absl::FromUnixSeconds(1'000'000);

// Counts the frames of a flood (one frame every `spacing`, `frames` of them)
// that are within the bound.
int WithinOfFlood(FrameRateBound& bound, int frames, absl::Duration spacing) {
  int within = 0;
  for (int k = 0; k < frames; ++k) {
    const absl::Time now = kStart + k * spacing;
    if (bound.Within(now)) {
      bound.Take(now);
      ++within;
    }
  }
  return within;
}

// 30 Hz, factor 1.5, burst 2 s: capacity 2 · 30 = 60 frames, refilled at
// 1.5 · 30 = 45 per second (the header's closed form).
TEST(FrameRateBound, ABurstOfItsCapacityThenItsRate) {
  FrameRateBound bound({1.5, 2.0}, 30.0, kStart);
  EXPECT_EQ(bound.capacity_frames(), 60.0);
  EXPECT_EQ(bound.rate_hz(), 45.0);
  // All at once: the 60 tokens, then none.
  EXPECT_EQ(WithinOfFlood(bound, 100, absl::ZeroDuration()), 60);
  // One second later 45 have accrued.
  const absl::Time later = kStart + absl::Seconds(1);
  int within = 0;
  for (int k = 0; k < 100; ++k) {
    if (bound.Within(later)) {
      bound.Take(later);
      ++within;
    }
  }
  EXPECT_EQ(within, 45);
  // A long pause refills to the capacity, not beyond.
  const absl::Time much_later = later + absl::Seconds(100);
  within = 0;
  for (int k = 0; k < 100; ++k) {
    if (bound.Within(much_later)) {
      bound.Take(much_later);
      ++within;
    }
  }
  EXPECT_EQ(within, 60);
}

// A client at its nominal rate is never beyond the bound (factor ≥ 1).
TEST(FrameRateBound, AClientAtItsNominalRateIsAlwaysWithin) {
  FrameRateBound bound({1.0, 0.0}, 120.0, kStart);
  EXPECT_EQ(bound.capacity_frames(), 1.0);  // at least one frame
  EXPECT_EQ(WithinOfFlood(bound, 12'000, absl::Microseconds(8334)), 12'000);
}

// The invariant of the header over seeded random floods: at most
// capacity + r · t frames within the first t seconds. And with a capacity of
// at least 2 frames the bucket is never full during a flood faster than r,
// so no token is lost to the cap: the flood gets that many, less the one
// accruing at the end.
TEST(FrameRateBound, NeverMoreThanCapacityPlusRateTimesTime) {
  std::mt19937_64 engine(17);
  std::uniform_real_distribution<double> rate(1.0, 240.0), factor(1.0, 4.0), burst(0.0, 5.0);
  for (int trial = 0; trial < 200; ++trial) {
    const double nominal = rate(engine);
    FrameRateBound bound({factor(engine), burst(engine)}, nominal, kStart);
    // 7.3 times the bound's rate for 3 s.
    const absl::Duration spacing = absl::Seconds(1.0 / (7.3 * bound.rate_hz()));
    const int frames = static_cast<int>(3.0 * 7.3 * bound.rate_hz());
    const int within = WithinOfFlood(bound, frames, spacing);
    const double elapsed_s = absl::ToDoubleSeconds((frames - 1) * spacing);
    const double most = bound.capacity_frames() + bound.rate_hz() * elapsed_s;
    EXPECT_LE(within, most + 1e-6) << trial;
    if (bound.capacity_frames() >= 2.0) {
      EXPECT_GE(within, most - 1.0) << trial;
    }
  }
}

// The clock is not trusted to rise: a time before the last one adds nothing.
TEST(FrameRateBound, ATimeBeforeTheLastOneAddsNoTokens) {
  FrameRateBound bound({1.0, 1.0}, 10.0, kStart + absl::Seconds(5));
  EXPECT_EQ(WithinOfFlood(bound, 20, absl::ZeroDuration()), 10);
  EXPECT_FALSE(bound.Within(kStart));
  EXPECT_FALSE(bound.Within(kStart + absl::Seconds(5)));
}

TEST(FrameRateBound, ValidateNamesTheFlag) {
  EXPECT_TRUE((FrameRateBound::Options{0.0, 2.0}.Validate().ok()));
  EXPECT_TRUE((FrameRateBound::Options{1.5, 0.0}.Validate().ok()));
  const absl::Status slow = FrameRateBound::Options{0.5, 2.0}.Validate();
  EXPECT_EQ(slow.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(slow.message().find("frame_rate_factor"), absl::string_view::npos);
  EXPECT_FALSE((FrameRateBound::Options{1.5, -1.0}.Validate().ok()));
  EXPECT_FALSE(
      (FrameRateBound::Options{1.5, std::numeric_limits<double>::infinity()}.Validate().ok()));
}

}  // namespace
}  // namespace mocap::server
