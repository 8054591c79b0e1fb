#include "core/filters/one_euro_filter.h"

#include <cmath>
#include <cstdint>
#include <limits>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/filters/filter_test_util.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

TEST(OneEuroFilter, FirstSamplePassesThrough) {
  const OneEuroFilter filter = *OneEuroFilter::Create({});
  OneEuroFilter::State state;
  EXPECT_EQ(filter.Filter(0.731, 123456, state), 0.731);
  EXPECT_TRUE(state.initialized);
  EXPECT_EQ(state.derivative, 0.0);
}

TEST(OneEuroFilter, WithZeroBetaIsTheFirstOrderLowPass) {
  // β = 0 fixes f_c = min_cutoff: y_n = α x_n + (1 − α) y_{n−1} with
  // α = 1/(1 + τ/T_e), τ = 1/(2π f_c). For a unit step after y_0 = 0 the
  // closed form is y_n = 1 − (1 − α)^n.
  OneEuroFilter::Options options;
  options.min_cutoff_hz = 2.0;
  const OneEuroFilter filter = *OneEuroFilter::Create(options);
  const double te = 1.0 / 60.0;
  const double alpha = 1.0 / (1.0 + (1.0 / (2.0 * kPi * 2.0)) / te);
  EXPECT_NEAR(OneEuroFilter::SmoothingFactor(2.0, te), alpha, 1e-15);
  OneEuroFilter::State state;
  filter.Filter(0.0, 0, state);
  for (int n = 1; n <= 120; ++n) {
    const double y = filter.Filter(1.0, motion::UniformTimeUs(n, 60.0), state);
    // UniformTimeUs rounds to the µs, so T_e varies by < 1e-6 s.
    EXPECT_NEAR(y, 1.0 - std::pow(1.0 - alpha, n), 1e-5) << "n " << n;
  }
}

TEST(OneEuroFilter, TakesTheStepFromTimestamps) {
  // A sample 3 frames after the previous one uses T_e = 3/30 s.
  OneEuroFilter::Options options;
  options.min_cutoff_hz = 1.0;
  const OneEuroFilter filter = *OneEuroFilter::Create(options);
  OneEuroFilter::State state;
  filter.Filter(0.0, 0, state);
  const double y = filter.Filter(1.0, 100000, state);
  EXPECT_NEAR(y, OneEuroFilter::SmoothingFactor(1.0, 0.1), 1e-15);
  // A repeated timestamp falls back to the nominal rate.
  const double before = state.value;
  const double z = filter.Filter(2.0, 100000, state);
  const double a = OneEuroFilter::SmoothingFactor(1.0, 1.0 / 30.0);
  EXPECT_NEAR(z, a * 2.0 + (1.0 - a) * before, 1e-15);
}

// A clock jump from INT64_MIN to INT64_MAX: T_e = 2⁶⁴ µs (as a double), so
// α is 1 to rounding and the output is the new sample. In int64 the
// difference would overflow (undefined; it came out negative).
TEST(OneEuroFilter, AFullRangeClockJumpIsAPositiveStep) {
  const OneEuroFilter filter = *OneEuroFilter::Create(OneEuroFilter::Options{});
  OneEuroFilter::State state;
  filter.Filter(0.0, std::numeric_limits<int64_t>::min(), state);
  const double y = filter.Filter(1.0, std::numeric_limits<int64_t>::max(), state);
  EXPECT_NEAR(y, 1.0, 1e-9);
  EXPECT_TRUE(std::isfinite(state.derivative));
}

TEST(OneEuroFilter, BetaReducesLagOnAFastRamp) {
  // The point of β: a larger cutoff when the signal moves fast, so less lag.
  auto lag_after_one_second = [](double beta) {
    OneEuroFilter::Options options;
    options.beta = beta;
    const OneEuroFilter filter = *OneEuroFilter::Create(options);
    OneEuroFilter::State state;
    double y = 0.0;
    for (int n = 0; n <= 30; ++n)
      y = filter.Filter(2.0 * n / 30.0, motion::UniformTimeUs(n, 30.0), state);
    return 2.0 - y;  // the ramp is at 2 m after 1 s
  };
  EXPECT_LT(lag_after_one_second(1.0), 0.5 * lag_after_one_second(0.0));
}

TEST(OneEuroFilter, RecordingHoldsMissingSamples) {
  testing::SineTakeOptions take_options;
  take_options.frame_count = 20;
  testing::SyntheticTake take = testing::MakeSineTake(take_options);
  take.recording.frames[5].confidence[1] = 0.0;
  for (int k = 0; k < 3; ++k) take.recording.frames[k].confidence[2] = 0.0;
  absl::StatusOr<motion::Recording> out = OneEuroFilterRecording(take.recording, {});
  ASSERT_THAT(out, IsOk());
  EXPECT_EQ(out->frames[5].positions_m.col(1), out->frames[4].positions_m.col(1));
  EXPECT_TRUE(std::isnan(out->frames[2].positions_m(0, 2)));
  EXPECT_EQ(out->frames[2].confidence[2], 0.0);
  EXPECT_EQ(out->frames[3].positions_m.col(2), take.recording.frames[3].positions_m.col(2));
  OneEuroFilter::Options bad;
  bad.min_cutoff_hz = 0.0;
  EXPECT_THAT(OneEuroFilterRecording(take.recording, bad),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("min_cutoff_hz")));
}

}  // namespace
}  // namespace mocap::filters
