#include "core/filters/kalman_filter.h"

#include <array>
#include <cmath>
#include <random>

#include "Eigen/Cholesky"
#include "core/filters/constant_velocity_model.h"
#include "gtest/gtest.h"
#include "tests/core/filters/filter_test_util.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::filters::testing::IsSymmetricPositiveDefinite;
using ::mocap::testing::MatricesNear;

TEST(KalmanFilter, OneStepMatchesHandComputedClosedForm) {
  ConstantVelocityModel::Options options;
  options.process_noise = 50.0;
  const ConstantVelocityModel model(options);
  const double dt = 0.1;
  AxisState state;
  state.x << 0.1, 0.5;
  state.P << 0.01, 0.0, 0.0, 0.25;
  // By hand: Q = 50 [[1e-4/4, 1e-3/2], [1e-3/2, 1e-2]] = [[0.00125, 0.025], [0.025, 0.5]];
  // x⁻ = [0.1 + 0.1·0.5, 0.5] = [0.15, 0.5];
  // P⁻ = [[0.01 + 0.01·0.25 + 0.00125, 0.1·0.25 + 0.025], [·, 0.25 + 0.5]]
  //    = [[0.01375, 0.05], [0.05, 0.75]].
  const AxisState predicted = PredictAxis(state, model.Transition(dt), model.ProcessNoise(dt));
  EXPECT_TRUE(MatricesNear(predicted.x, Eigen::Vector2d(0.15, 0.5), 1e-15));
  Eigen::Matrix2d expected_P;
  expected_P << 0.01375, 0.05, 0.05, 0.75;
  EXPECT_TRUE(MatricesNear(predicted.P, expected_P, 1e-15));
  // z = 0.2, r = 0.00625: S = 0.02, K = [0.6875, 2.5], innovation 0.05:
  // x̂ = [0.184375, 0.625]; P = P⁻ − S K Kᵀ = [[0.004296875, 0.015625], [0.015625, 0.625]].
  const AxisUpdate update = KalmanUpdateAxis(predicted, 0.2, 0.00625);
  EXPECT_TRUE(MatricesNear(update.state.x, Eigen::Vector2d(0.184375, 0.625), 1e-15));
  Eigen::Matrix2d expected_updated;
  expected_updated << 0.004296875, 0.015625, 0.015625, 0.625;
  EXPECT_TRUE(MatricesNear(update.state.P, expected_updated, 1e-15));
  EXPECT_FALSE(update.clipped);
  EXPECT_FALSE(update.coasted);
}

TEST(KalmanFilter, SteadyStateMatchesAlphaBetaClosedForm) {
  // For the piecewise white-noise acceleration model the steady-state KF is
  // the α-β filter with the closed-form solution of the discrete algebraic
  // Riccati equation in the tracking index Λ = σ_a Δt²/σ_w (Kalata 1984;
  // Bar-Shalom, Li, Kirubarajan 2001, §6.5.3):
  //   α = −(Λ² + 8Λ − (Λ + 4)√(Λ² + 8Λ))/8,  β = (Λ² + 4Λ − Λ√(Λ² + 8Λ))/4,
  //   K = [α, β/Δt],  P = σ_w² [[α, β/Δt], [β/Δt, β(α − β/2)/((1 − α)Δt²)]].
  for (const double q : {5.0, 50.0, 500.0}) {
    ConstantVelocityModel::Options options;
    options.process_noise = q;
    const ConstantVelocityModel model(options);
    const double dt = 1.0 / 30.0, sigma = 0.07, r = sigma * sigma;
    AxisState state{Eigen::Vector2d::Zero(), model.InitialCovariance(r)};
    Eigen::Vector2d gain = Eigen::Vector2d::Zero();
    for (int k = 0; k < 5000; ++k) {
      const AxisState predicted = PredictAxis(state, model.Transition(dt), model.ProcessNoise(dt));
      gain = predicted.P.col(0) / (predicted.P(0, 0) + r);
      state = KalmanUpdateAxis(predicted, 0.0, r).state;
    }
    const double index = std::sqrt(q) * dt * dt / sigma;
    const double root = std::sqrt(index * index + 8.0 * index);
    const double alpha = -(index * index + 8.0 * index - (index + 4.0) * root) / 8.0;
    const double beta = (index * index + 4.0 * index - index * root) / 4.0;
    EXPECT_TRUE(MatricesNear(gain, Eigen::Vector2d(alpha, beta / dt), 1e-9)) << "q = " << q;
    Eigen::Matrix2d expected_P;
    expected_P << alpha, beta / dt, beta / dt,
        beta * (alpha - beta / 2.0) / ((1.0 - alpha) * dt * dt);
    expected_P *= r;
    EXPECT_TRUE(MatricesNear(state.P, expected_P, 1e-9 * expected_P.cwiseAbs().maxCoeff()))
        << "q = " << q;
  }
}

TEST(KalmanFilter, SteadyStateOfContinuousFormMatchesSixStateRiccatiRecursion) {
  // An independent recursion written here with 6×6 matrices: P⁻ = F P Fᵀ + Q,
  // P = P⁻ − P⁻Hᵀ(H P⁻ Hᵀ + R)⁻¹ H P⁻, different σ per axis.
  ConstantVelocityModel::Options options;
  options.process_noise = 20.0;
  options.process_noise_form = ProcessNoiseForm::kContinuousWhiteAcceleration;
  const ConstantVelocityModel model(options);
  const double dt = 1.0 / 60.0;
  const Eigen::Vector3d variances(0.0004, 0.0009, 0.0025);
  using Matrix6 = Eigen::Matrix<double, 6, 6>;
  Matrix6 F = Matrix6::Identity();
  F.topRightCorner<3, 3>() = dt * Eigen::Matrix3d::Identity();
  Matrix6 Q = Matrix6::Zero();
  const double q = 20.0;
  Q.topLeftCorner<3, 3>() = q * dt * dt * dt / 3.0 * Eigen::Matrix3d::Identity();
  Q.topRightCorner<3, 3>() = q * dt * dt / 2.0 * Eigen::Matrix3d::Identity();
  Q.bottomLeftCorner<3, 3>() = q * dt * dt / 2.0 * Eigen::Matrix3d::Identity();
  Q.bottomRightCorner<3, 3>() = q * dt * Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 3, 6> H = Eigen::Matrix<double, 3, 6>::Zero();
  H.leftCols<3>().setIdentity();
  const Eigen::Matrix3d R = variances.asDiagonal();
  Matrix6 P6 = Matrix6::Identity();
  std::array<AxisState, 3> axes;
  for (int k = 0; k < 3000; ++k) {
    const Matrix6 predicted = F * P6 * F.transpose() + Q;
    const Eigen::Matrix3d S = H * predicted * H.transpose() + R;
    P6 = predicted - predicted * H.transpose() * S.ldlt().solve(H * predicted);
    for (int i = 0; i < 3; ++i) {
      axes[i] = KalmanUpdateAxis(PredictAxis(axes[i], model.Transition(dt), model.ProcessNoise(dt)),
                                 0.0, variances[i])
                    .state;
    }
  }
  for (int i = 0; i < 3; ++i) {
    Eigen::Matrix2d block;
    block << P6(i, i), P6(i, 3 + i), P6(3 + i, i), P6(3 + i, 3 + i);
    EXPECT_TRUE(MatricesNear(axes[i].P, block, 1e-12)) << "axis " << i;
  }
  // The 6×6 solution is block-diagonal per axis: the decoupling of §1.1.
  EXPECT_NEAR(P6(0, 1), 0.0, 1e-15);
  EXPECT_NEAR(P6(0, 4), 0.0, 1e-15);
}

TEST(KalmanFilter, CovarianceStaysSymmetricPositiveDefiniteOverSeededRuns) {
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> dt_draw(0.001, 0.2);
    std::normal_distribution<double> measurement(0.0, 1.0);
    ConstantVelocityModel::Options options;
    options.process_noise = std::exp(std::uniform_real_distribution<double>(-3.0, 8.0)(rng));
    options.process_noise_form = seed % 2 == 0 ? ProcessNoiseForm::kContinuousWhiteAcceleration
                                               : ProcessNoiseForm::kPiecewiseWhiteAcceleration;
    const ConstantVelocityModel model(options);
    const double r = std::exp(std::uniform_real_distribution<double>(-12.0, 0.0)(rng));
    AxisState state{Eigen::Vector2d::Zero(), model.InitialCovariance(r)};
    for (int k = 0; k < 2000; ++k) {
      const double dt = dt_draw(rng);
      state = KalmanUpdateAxis(PredictAxis(state, model.Transition(dt), model.ProcessNoise(dt)),
                               measurement(rng), r)
                  .state;
      ASSERT_TRUE(IsSymmetricPositiveDefinite(state.P)) << "seed " << seed << " frame " << k;
    }
  }
}

}  // namespace
}  // namespace mocap::filters
