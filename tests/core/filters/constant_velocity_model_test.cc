#include "core/filters/constant_velocity_model.h"

#include <cmath>
#include <limits>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

TEST(ConstantVelocityModel, StepSecondsComesFromTimestampsWithNominalFallback) {
  ConstantVelocityModel::Options options;
  options.nominal_rate_hz = 25.0;
  const ConstantVelocityModel model(options);
  EXPECT_DOUBLE_EQ(model.StepSeconds(true, 1000, 67667), 0.066667);   // a skipped frame at 30 Hz
  EXPECT_DOUBLE_EQ(model.StepSeconds(false, 0, 5000), 1.0 / 25.0);    // first frame
  EXPECT_DOUBLE_EQ(model.StepSeconds(true, 5000, 5000), 1.0 / 25.0);  // Δt = 0
  EXPECT_DOUBLE_EQ(model.StepSeconds(true, 9000, 5000), 1.0 / 25.0);  // time went back
}

// A capture clock that jumps from INT64_MIN to INT64_MAX: the step is
// 2⁶⁴ − 1 µs, positive (in int64 the difference overflows, which is undefined
// behaviour; UBSan in the asan stage reports it), not a negative Δt.
TEST(ConstantVelocityModel, StepSecondsOfAFullRangeClockJumpIsPositiveAndExact) {
  const ConstantVelocityModel model(ConstantVelocityModel::Options{});
  constexpr int64_t kMin = std::numeric_limits<int64_t>::min();
  constexpr int64_t kMax = std::numeric_limits<int64_t>::max();
  // 2⁶⁴ − 1 rounds to 2⁶⁴ as a double: 18446744073709.551616 s.
  EXPECT_DOUBLE_EQ(model.StepSeconds(true, kMin, kMax), std::ldexp(1.0, 64) * 1e-6);
  EXPECT_DOUBLE_EQ(model.StepSeconds(true, -1, kMax), std::ldexp(1.0, 63) * 1e-6);
  EXPECT_DOUBLE_EQ(model.StepSeconds(true, kMin, kMin + 1), 1e-6);
}

TEST(ConstantVelocityModel, PiecewiseProcessNoiseIsFilterPysDiscreteWhiteNoise) {
  ConstantVelocityModel::Options options;
  options.process_noise = 4.0;
  const ConstantVelocityModel model(options);
  const double dt = 0.5;
  // q [[Δt⁴/4, Δt³/2], [Δt³/2, Δt²]] with q = 4, Δt = 0.5 (algorithms.md §1.1).
  Eigen::Matrix2d expected;
  expected << 4.0 * 0.0625 / 4.0, 4.0 * 0.125 / 2.0, 4.0 * 0.125 / 2.0, 4.0 * 0.25;
  EXPECT_TRUE(MatricesNear(model.ProcessNoise(dt), expected, 1e-15));
  // It is G q Gᵀ for the per-step acceleration gain G = [Δt²/2, Δt].
  const Eigen::Vector2d G(dt * dt / 2.0, dt);
  EXPECT_TRUE(MatricesNear(model.ProcessNoise(dt), 4.0 * G * G.transpose(), 1e-15));
  Eigen::Matrix2d F;
  F << 1.0, 0.5, 0.0, 1.0;
  EXPECT_TRUE(MatricesNear(model.Transition(dt), F, 0.0));
}

TEST(ConstantVelocityModel, ContinuousProcessNoiseIsTheIntegralOfWhiteAcceleration) {
  ConstantVelocityModel::Options options;
  options.process_noise = 3.0;
  options.process_noise_form = ProcessNoiseForm::kContinuousWhiteAcceleration;
  const ConstantVelocityModel model(options);
  const double dt = 0.2;
  // Q = ∫₀^Δt F(τ) [0;1] q [0 1] F(τ)ᵀ dτ, by the midpoint rule with many steps.
  Eigen::Matrix2d integral = Eigen::Matrix2d::Zero();
  const int steps = 20000;
  for (int n = 0; n < steps; ++n) {
    const double tau = (n + 0.5) * dt / steps;
    const Eigen::Vector2d g(tau, 1.0);
    integral += 3.0 * g * g.transpose() * (dt / steps);
  }
  EXPECT_TRUE(MatricesNear(model.ProcessNoise(dt), integral, 1e-9));
}

TEST(ConstantVelocityModel, InitialCovarianceUsesMeasurementAndVelocitySigma) {
  ConstantVelocityModel::Options options;
  options.initial_velocity_sigma_mps = 1.5;
  const ConstantVelocityModel model(options);
  EXPECT_TRUE(MatricesNear(model.InitialCovariance(0.0049),
                           Eigen::Vector2d(0.0049, 2.25).asDiagonal().toDenseMatrix(), 1e-15));
}

TEST(ConstantVelocityModelOptions, ValidateRejectsNonPositiveValues) {
  ConstantVelocityModel::Options options;
  EXPECT_THAT(options.Validate(), IsOk());
  options.process_noise = 0.0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("process_noise")));
  options = {};
  options.nominal_rate_hz = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("nominal_rate_hz")));
  options = {};
  options.initial_velocity_sigma_mps = -1.0;
  EXPECT_THAT(options.Validate(), StatusIs(absl::StatusCode::kInvalidArgument,
                                           HasSubstr("initial_velocity_sigma_mps")));
}

TEST(MeasurementNoise, FromSigmasSquaresEachAxis) {
  const MeasurementNoise noise = MeasurementNoise::FromSigmas(Eigen::Vector3d(0.01, 0.02, 0.05));
  EXPECT_TRUE(MatricesNear(noise.variances_m2, Eigen::Vector3d(1e-4, 4e-4, 25e-4), 1e-18));
  EXPECT_TRUE(MatricesNear(noise.sigmas_m(), Eigen::Vector3d(0.01, 0.02, 0.05), 1e-15));
  EXPECT_THAT(noise.Validate(), IsOk());
  // The default is the paper's 7 cm AWGN.
  EXPECT_TRUE(MatricesNear(MeasurementNoise{}.sigmas_m(), Eigen::Vector3d::Constant(0.07), 1e-15));
  EXPECT_THAT(MeasurementNoise::FromSigma(0.0).Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("variance")));
}

}  // namespace
}  // namespace mocap::filters
