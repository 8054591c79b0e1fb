#include "core/filters/extended_kalman_filter.h"

#include <random>

#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::testing::MatricesNear;

AxisState RandomPredicted(std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> positive(0.001, 0.1);
  AxisState s;
  s.x << normal(rng), normal(rng);
  const double a = positive(rng), c = positive(rng);
  const double b = 0.9 * std::sqrt(a * c) * std::uniform_real_distribution<double>(-1.0, 1.0)(rng);
  s.P << a, b, b, c;
  return s;
}

TEST(ExtendedKalmanFilter, EqualsKalmanFilterWhenNothingIsCensored) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const AxisState predicted = RandomPredicted(rng);
    const double z = normal(rng);
    const AxisUpdate kf = KalmanUpdateAxis(predicted, z, 0.0049);
    const AxisUpdate ekf = ExtendedUpdateAxis(predicted, z, 0.0049, AxisBand{});
    EXPECT_TRUE(MatricesNear(ekf.state.x, kf.state.x, 1e-9));
    EXPECT_TRUE(MatricesNear(ekf.state.P, kf.state.P, 1e-9));
    EXPECT_FALSE(ekf.clipped);
    EXPECT_FALSE(ekf.coasted);
  }
}

TEST(ExtendedKalmanFilter, InsideTheBandFeedsTheClippedMeasurement) {
  // §2.1(a): prediction inside the band → H = 1, measurement y = clip(z).
  AxisState predicted;
  predicted.x << 1.0, 0.2;
  predicted.P << 0.004, 0.01, 0.01, 0.3;
  const AxisBand band{0.9, 1.1};
  const AxisUpdate ekf = ExtendedUpdateAxis(predicted, 1.6, 0.0049, band);
  const AxisUpdate kf_clipped = KalmanUpdateAxis(predicted, 1.1, 0.0049);
  EXPECT_TRUE(ekf.clipped);
  EXPECT_FALSE(ekf.coasted);
  EXPECT_TRUE(MatricesNear(ekf.state.x, kf_clipped.state.x, 1e-15));
  EXPECT_TRUE(MatricesNear(ekf.state.P, kf_clipped.state.P, 1e-15));
}

TEST(ExtendedKalmanFilter, OutsideTheBandTheJacobianIsZeroAndTheAxisCoasts) {
  // §2.1(a): prediction outside the band → H = 0, K = 0, x̂ = x⁻, P = P⁻.
  AxisState predicted;
  predicted.x << 1.3, 0.2;
  predicted.P << 0.004, 0.01, 0.01, 0.3;
  for (const double z : {1.0, 1.05, 2.0}) {
    const AxisUpdate ekf = ExtendedUpdateAxis(predicted, z, 0.0049, AxisBand{0.9, 1.1});
    EXPECT_TRUE(ekf.coasted);
    EXPECT_TRUE(MatricesNear(ekf.state.x, predicted.x, 0.0));
    EXPECT_TRUE(MatricesNear(ekf.state.P, predicted.P, 0.0));
    EXPECT_EQ(ekf.clipped, z > 1.1);
  }
}

}  // namespace
}  // namespace mocap::filters
