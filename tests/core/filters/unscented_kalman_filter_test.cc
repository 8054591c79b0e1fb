#include "core/filters/unscented_kalman_filter.h"

#include <cmath>
#include <random>

#include "core/filters/constant_velocity_model.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

AxisState RandomState(std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> positive(0.001, 0.1);
  AxisState s;
  s.x << normal(rng), normal(rng);
  const double a = positive(rng), c = positive(rng);
  const double b = 0.9 * std::sqrt(a * c) * std::uniform_real_distribution<double>(-1.0, 1.0)(rng);
  s.P << a, b, b, c;
  return s;
}

TEST(UnscentedKalmanFilter, WeightsAreMerwesScaledSigmaPoints) {
  // α = 1, β = 2, κ = 1, n = 2: λ = 1·3 − 2 = 1, Wm0 = 1/3, Wc0 = 1/3 + 1 − 1 + 2, W_i = 1/6.
  const UnscentedKalmanFilter ukf = *UnscentedKalmanFilter::Create({});
  EXPECT_DOUBLE_EQ(ukf.lambda(), 1.0);
  EXPECT_DOUBLE_EQ(ukf.mean_weights()[0], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(ukf.covariance_weights()[0], 1.0 / 3.0 + 2.0);
  for (int i = 1; i < 5; ++i) {
    EXPECT_DOUBLE_EQ(ukf.mean_weights()[i], 1.0 / 6.0);
    EXPECT_DOUBLE_EQ(ukf.covariance_weights()[i], 1.0 / 6.0);
  }
  EXPECT_NEAR(ukf.mean_weights().sum(), 1.0, 1e-15);
}

TEST(UnscentedKalmanFilter, SigmaPointsReproduceMeanAndCovariance) {
  std::mt19937_64 rng(5);
  const UnscentedKalmanFilter ukf = *UnscentedKalmanFilter::Create({});
  for (int trial = 0; trial < 50; ++trial) {
    const AxisState s = RandomState(rng);
    const auto chi = ukf.SigmaPoints(s);
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int i = 0; i < 5; ++i) mean += ukf.mean_weights()[i] * chi.col(i);
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (int i = 1; i < 5; ++i)
      cov += ukf.mean_weights()[i] * (chi.col(i) - mean) * (chi.col(i) - mean).transpose();
    EXPECT_TRUE(MatricesNear(mean, s.x, 1e-12));
    EXPECT_TRUE(MatricesNear(cov, s.P, 1e-12));
  }
}

TEST(UnscentedKalmanFilter, EqualsKalmanFilterWhenNothingIsCensored) {
  // The unscented transform is exact for linear maps (algorithms.md §2.1), also
  // for FilterPy's small α = 1e-3 thanks to the deviation form of the means.
  const ConstantVelocityModel model(ConstantVelocityModel::Options{});
  const Eigen::Matrix2d F = model.Transition(1.0 / 30.0), Q = model.ProcessNoise(1.0 / 30.0);
  for (const double alpha : {1.0, 0.5, 1e-3}) {
    UnscentedKalmanFilter::Options options;
    options.alpha = alpha;
    options.kappa = 0.0;
    const UnscentedKalmanFilter ukf = *UnscentedKalmanFilter::Create(options);
    std::mt19937_64 rng(9);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (int trial = 0; trial < 100; ++trial) {
      const AxisState s = RandomState(rng);
      const AxisState ukf_predicted = ukf.Predict(s, F, Q);
      const AxisState kf_predicted = PredictAxis(s, F, Q);
      EXPECT_TRUE(MatricesNear(ukf_predicted.x, kf_predicted.x, 1e-9)) << "alpha " << alpha;
      EXPECT_TRUE(MatricesNear(ukf_predicted.P, kf_predicted.P, 1e-9)) << "alpha " << alpha;
      const double z = normal(rng);
      const AxisUpdate u = ukf.Update(kf_predicted, z, 0.0049, AxisBand{});
      const AxisUpdate k = KalmanUpdateAxis(kf_predicted, z, 0.0049);
      EXPECT_TRUE(MatricesNear(u.state.x, k.state.x, 1e-9)) << "alpha " << alpha;
      EXPECT_TRUE(MatricesNear(u.state.P, k.state.P, 1e-9)) << "alpha " << alpha;
      EXPECT_FALSE(u.clipped || u.coasted);
    }
  }
}

TEST(UnscentedKalmanFilter, PushesSigmaPointsThroughTheClip) {
  const UnscentedKalmanFilter ukf = *UnscentedKalmanFilter::Create({});
  AxisState predicted;
  predicted.x << 1.0, 0.0;
  predicted.P << 0.0025, 0.0, 0.0, 0.04;  // σ_p = 5 cm: sigma points at 1 ± √3·0.05
  const double r = 0.0049;

  // Every sigma point inside a wide band: the KF update with the clipped measurement.
  const AxisUpdate inside = ukf.Update(predicted, 1.8, r, AxisBand{0.5, 1.5});
  const AxisUpdate kf_clipped = KalmanUpdateAxis(predicted, 1.5, r);
  EXPECT_TRUE(inside.clipped);
  EXPECT_TRUE(MatricesNear(inside.state.x, kf_clipped.state.x, 1e-12));
  EXPECT_TRUE(MatricesNear(inside.state.P, kf_clipped.state.P, 1e-12));

  // Every sigma point above the band: Z_i = T_U for all, Pxz = 0, no update.
  const AxisUpdate above = ukf.Update(predicted, 0.5, r, AxisBand{0.0, 0.8});
  EXPECT_TRUE(above.coasted);
  EXPECT_TRUE(MatricesNear(above.state.x, predicted.x, 0.0));
  EXPECT_TRUE(MatricesNear(above.state.P, predicted.P, 0.0));

  // T_U = 1.05 cuts the spread: the point at 1 + √3·0.05 = 1.087 is clipped, so
  // the predicted measurement is pulled below μ and the gain is below the KF's.
  const double z = 1.02;
  const AxisUpdate cut = ukf.Update(predicted, z, r, AxisBand{0.5, 1.05});
  const AxisUpdate kf = KalmanUpdateAxis(predicted, z, r);
  EXPECT_FALSE(cut.clipped);
  EXPECT_FALSE(cut.coasted);
  // ẑ = μ − W·(1.087 − 1.05) with W = 1/6: K(z − ẑ) > K_kf(z − μ) would need
  // a larger gain; instead the clipped point shrinks both S and Pxz.
  const double z_hat = 1.0 - (std::sqrt(3.0) * 0.05 - 0.05) / 6.0;
  const double gain_p = (cut.state.x[0] - predicted.x[0]) / (z - z_hat);
  const double kf_gain_p = (kf.state.x[0] - predicted.x[0]) / (z - predicted.x[0]);
  EXPECT_GT(gain_p, 0.0);
  EXPECT_LT(gain_p, kf_gain_p);
  EXPECT_LT(cut.state.P(0, 0), predicted.P(0, 0));
}

TEST(UnscentedKalmanFilterOptions, ValidateRejectsOutOfRange) {
  UnscentedKalmanFilter::Options options;
  options.alpha = 0.0;
  EXPECT_THAT(UnscentedKalmanFilter::Create(options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("alpha")));
  options = {};
  options.kappa = -2.0;
  EXPECT_THAT(UnscentedKalmanFilter::Create(options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("kappa")));
  options = {};
  options.beta = -1.0;
  EXPECT_THAT(UnscentedKalmanFilter::Create(options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("beta")));
}

}  // namespace
}  // namespace mocap::filters
