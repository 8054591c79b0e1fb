#include "core/filters/rts_smoother.h"

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "Eigen/Cholesky"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/filters/filter_test_util.h"
#include "tests/core/filters/kalman_filter6.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::filters::testing::MakeSineTake;
using ::mocap::filters::testing::PerCoordinateRmse;
using ::mocap::filters::testing::PositionsOf;
using ::mocap::filters::testing::SineTakeOptions;
using ::mocap::filters::testing::SyntheticTake;
using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;

TEST(RtsSmoother, PerAxisPassEqualsASixStateRtsWrittenHere) {
  // Filter with KalmanFilter6, smooth with the 6×6 RTS equations of
  // algorithms.md §4.3 written out here, and compare with RtsSmoothAxis on
  // the per-axis history of the same filter.
  const ConstantVelocityModel model(ConstantVelocityModel::Options{});
  const MeasurementNoise noise = MeasurementNoise::FromSigmas(Eigen::Vector3d(0.04, 0.07, 0.1));
  const KalmanFilter6 filter(model, noise);
  std::mt19937_64 rng(81);
  std::normal_distribution<double> normal(0.0, 1.0);
  const int n = 120;
  std::vector<KalmanFilter6::State> filtered(n);
  std::vector<double> dts(n, 0.0);
  std::array<std::vector<AxisFilterStep>, 3> history;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d z(std::sin(0.2 * k) + 0.04 * normal(rng), 0.5 + 0.07 * normal(rng),
                            0.02 * k + 0.1 * normal(rng));
    if (k == 0) {
      filtered[k] = filter.Initialize(z);
    } else {
      dts[k] = (k % 5 == 0 ? 2.0 : 1.0) / 30.0;
      filtered[k] = filter.Update(filter.Predict(filtered[k - 1], dts[k]), z);
    }
    for (int i = 0; i < 3; ++i) {
      AxisFilterStep step;
      step.filtered.x << filtered[k].x[i], filtered[k].x[3 + i];
      step.filtered.P << filtered[k].P(i, i), filtered[k].P(i, 3 + i), filtered[k].P(3 + i, i),
          filtered[k].P(3 + i, 3 + i);
      step.transition = model.Transition(dts[k]);
      step.process_noise = model.ProcessNoise(dts[k]);
      step.restart = k == 0;
      history[i].push_back(step);
    }
  }
  // 6×6 RTS.
  std::vector<KalmanFilter6::State> smoothed(n);
  smoothed[n - 1] = filtered[n - 1];
  for (int k = n - 2; k >= 0; --k) {
    const KalmanFilter6::Matrix6 F = filter.Transition(dts[k + 1]);
    const KalmanFilter6::Matrix6 predicted_P =
        F * filtered[k].P * F.transpose() + filter.ProcessNoise(dts[k + 1]);
    const KalmanFilter6::Matrix6 C =
        predicted_P.ldlt().solve(F * filtered[k].P).transpose();  // P Fᵀ P⁻¹_{k+1|k}
    smoothed[k].x = filtered[k].x + C * (smoothed[k + 1].x - F * filtered[k].x);
    smoothed[k].P = filtered[k].P + C * (smoothed[k + 1].P - predicted_P) * C.transpose();
  }
  for (int i = 0; i < 3; ++i) {
    const std::vector<AxisState> axis = RtsSmoothAxis(history[i]);
    ASSERT_EQ(axis.size(), static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) {
      EXPECT_NEAR(axis[k].x[0], smoothed[k].x[i], 1e-10) << "axis " << i << " frame " << k;
      EXPECT_NEAR(axis[k].x[1], smoothed[k].x[3 + i], 1e-9) << "axis " << i << " frame " << k;
      EXPECT_NEAR(axis[k].P(0, 0), smoothed[k].P(i, i), 1e-12) << "axis " << i << " frame " << k;
    }
    // The last frame is the filtered one; every smoothed P is at most the filtered P.
    EXPECT_TRUE(MatricesNear(axis.back().x, history[i].back().filtered.x, 0.0));
    for (int k = 0; k < n; ++k) EXPECT_LE(axis[k].P(0, 0), history[i][k].filtered.P(0, 0) + 1e-15);
  }
}

TEST(RtsSmoother, DoesNotLinkAcrossARestart) {
  const ConstantVelocityModel model(ConstantVelocityModel::Options{});
  std::vector<AxisFilterStep> history(6);
  for (int k = 0; k < 6; ++k) {
    history[k].filtered.x << 0.1 * k, 1.0;
    history[k].filtered.P << 0.004, 0.001, 0.001, 0.2;
    history[k].transition = model.Transition(1.0 / 30.0);
    history[k].process_noise = model.ProcessNoise(1.0 / 30.0);
  }
  history[0].restart = true;
  history[3].restart = true;  // re-initialised at frame 3: frame 2 ends a segment
  const std::vector<AxisState> smoothed = RtsSmoothAxis(history);
  EXPECT_TRUE(MatricesNear(smoothed[2].x, history[2].filtered.x, 0.0));
  EXPECT_TRUE(MatricesNear(smoothed[2].P, history[2].filtered.P, 0.0));
  EXPECT_FALSE(MatricesNear(smoothed[1].x, history[1].filtered.x, 1e-6));
}

TEST(RtsSmoother, SmoothedRmseIsBelowTheFiltersOnANoisySine) {
  for (const FilterMethod method : {FilterMethod::kKalman, FilterMethod::kTobit}) {
    SineTakeOptions take_options;
    take_options.seed = 91;
    take_options.frame_count = 400;
    const SyntheticTake take = MakeSineTake(take_options);
    FilterBank::Options options;
    options.method = method;
    const FilterBank bank = *FilterBank::Create(6, options);
    absl::StatusOr<motion::Recording> filtered = FilterRecording(bank, take.recording);
    absl::StatusOr<motion::Recording> smoothed = RtsSmoothRecording(bank, take.recording);
    ASSERT_THAT(filtered, IsOk());
    ASSERT_THAT(smoothed, IsOk());
    const double filter_rmse = PerCoordinateRmse(PositionsOf(*filtered), take.truth, 30);
    const double smoother_rmse = PerCoordinateRmse(PositionsOf(*smoothed), take.truth, 30);
    EXPECT_LT(smoother_rmse, 0.85 * filter_rmse)
        << "method " << static_cast<int>(method) << ": filter " << filter_rmse << " smoother "
        << smoother_rmse;
    // The last frame of the smoother is the filtered frame.
    EXPECT_TRUE(MatricesNear(smoothed->frames.back().positions_m,
                             filtered->frames.back().positions_m, 0.0));
  }
}

TEST(RtsSmoother, JointsNotYetSeenStayNaN) {
  SineTakeOptions take_options;
  take_options.frame_count = 40;
  SyntheticTake take = MakeSineTake(take_options);
  for (int k = 0; k < 10; ++k) take.recording.frames[k].confidence[2] = 0.0;
  const FilterBank bank = *FilterBank::Create(6, FilterBank::Options{});
  absl::StatusOr<motion::Recording> smoothed = RtsSmoothRecording(bank, take.recording);
  ASSERT_THAT(smoothed, IsOk());
  EXPECT_TRUE(std::isnan(smoothed->frames[9].positions_m(0, 2)));
  EXPECT_EQ(smoothed->frames[9].confidence[2], 0.0);
  EXPECT_TRUE(std::isfinite(smoothed->frames[10].positions_m(0, 2)));
  EXPECT_EQ(smoothed->frames[10].confidence[2], 1.0);
}

}  // namespace
}  // namespace mocap::filters
