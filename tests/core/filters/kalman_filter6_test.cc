#include "tests/core/filters/kalman_filter6.h"

#include <array>
#include <random>

#include "core/filters/kalman_filter.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::testing::MatricesNear;

TEST(KalmanFilter6, EqualsThreeIndependentAxisFilters) {
  // The decoupling of algorithms.md §1.1 is exact: with axis-separable F, Q,
  // H, R and P0 the 6-state filter (LDLT solve, Joseph form) and three 2-state
  // scalar filters give the same x and P, here over jittered Δt and distinct σ.
  for (const ProcessNoiseForm form : {ProcessNoiseForm::kPiecewiseWhiteAcceleration,
                                      ProcessNoiseForm::kContinuousWhiteAcceleration}) {
    ConstantVelocityModel::Options options;
    options.process_noise_form = form;
    const ConstantVelocityModel model(options);
    const MeasurementNoise noise = MeasurementNoise::FromSigmas(Eigen::Vector3d(0.03, 0.05, 0.09));
    const KalmanFilter6 filter6(model, noise);
    std::mt19937_64 rng(11);
    std::normal_distribution<double> jitter(0.0, 1.0);
    const Eigen::Vector3d first(0.2, 1.1, 2.5);
    KalmanFilter6::State state6 = filter6.Initialize(first);
    std::array<AxisState, 3> axes;
    for (int i = 0; i < 3; ++i) {
      axes[i].x = Eigen::Vector2d(first[i], 0.0);
      axes[i].P = model.InitialCovariance(noise.variances_m2[i]);
    }
    for (int k = 1; k < 400; ++k) {
      const double dt = (k % 7 == 0 ? 2.0 : 1.0) / 30.0 + 0.002 * jitter(rng);
      const Eigen::Vector3d z(std::sin(0.1 * k) + 0.03 * jitter(rng), 1.1 + 0.05 * jitter(rng),
                              2.5 + 0.01 * k + 0.09 * jitter(rng));
      state6 = filter6.Update(filter6.Predict(state6, dt), z);
      for (int i = 0; i < 3; ++i) {
        axes[i] =
            KalmanUpdateAxis(PredictAxis(axes[i], model.Transition(dt), model.ProcessNoise(dt)),
                             z[i], noise.variances_m2[i])
                .state;
      }
    }
    KalmanFilter6::Matrix6 P_axes = KalmanFilter6::Matrix6::Zero();
    KalmanFilter6::Vector6 x_axes;
    for (int i = 0; i < 3; ++i) {
      x_axes[i] = axes[i].x[0];
      x_axes[3 + i] = axes[i].x[1];
      P_axes(i, i) = axes[i].P(0, 0);
      P_axes(i, 3 + i) = axes[i].P(0, 1);
      P_axes(3 + i, i) = axes[i].P(1, 0);
      P_axes(3 + i, 3 + i) = axes[i].P(1, 1);
    }
    EXPECT_TRUE(MatricesNear(state6.x, x_axes, 1e-12));
    EXPECT_TRUE(MatricesNear(state6.P, P_axes, 1e-12));
  }
}

TEST(KalmanFilter6, MatricesAreThePapersEquations) {
  const ConstantVelocityModel model(ConstantVelocityModel::Options{});
  const KalmanFilter6 filter(model, MeasurementNoise::FromSigma(0.07));
  // (3): identity with Δt on the position-velocity diagonal.
  KalmanFilter6::Matrix6 F = KalmanFilter6::Matrix6::Identity();
  for (int i = 0; i < 3; ++i) F(i, 3 + i) = 0.04;
  EXPECT_TRUE(MatricesNear(filter.Transition(0.04), F, 0.0));
  // (6): H = [I3 0].
  Eigen::Matrix<double, 3, 6> H = Eigen::Matrix<double, 3, 6>::Zero();
  H(0, 0) = H(1, 1) = H(2, 2) = 1.0;
  EXPECT_TRUE(MatricesNear(KalmanFilter6::MeasurementMatrix(), H, 0.0));
  EXPECT_TRUE(MatricesNear(filter.MeasurementCovariance(),
                           (0.0049 * Eigen::Matrix3d::Identity()).eval(), 1e-15));
}

}  // namespace
}  // namespace mocap::filters
