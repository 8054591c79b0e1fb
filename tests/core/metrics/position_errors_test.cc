#include "core/metrics/position_errors.h"

#include <cmath>
#include <random>

#include "core/motion/motion.h"
#include "core/skeleton/builtin.h"
#include "core/synth/walk.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::metrics {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

motion::Recording WalkAt30Hz(double duration_s) {
  synth::WalkOptions options;
  options.duration_s = duration_s;
  options.rate_hz = 30.0;
  return *synth::Walk(options);
}

// The truth plus i.i.d. N(0, σ²) on every coordinate.
motion::Recording WithGaussianNoise(const motion::Recording& truth, double sigma_m, uint64_t seed) {
  std::mt19937_64 engine(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  motion::Recording estimate = truth;
  for (motion::Frame& frame : estimate.frames) {
    for (int j = 0; j < frame.positions_m.cols(); ++j) {
      for (int d = 0; d < 3; ++d) frame.positions_m(d, j) += noise(engine);
    }
  }
  return estimate;
}

TEST(ComparePositions, MatchesANaiveLoopOverFramesJointsAndAxes) {
  const motion::Recording truth = WalkAt30Hz(3.0);
  const motion::Recording estimate = WithGaussianNoise(truth, 0.05, 1);
  absl::StatusOr<PositionErrors> errors = ComparePositions(estimate, truth);
  ASSERT_THAT(errors, IsOk());
  // Independent computation: scalar loops, algorithms.md §6 term by term.
  const int K = truth.frame_count();
  const int J = truth.skeleton.joint_count();
  double squares = 0.0, distances = 0.0;
  Eigen::VectorXd joint_squares = Eigen::VectorXd::Zero(J),
                  joint_distances = Eigen::VectorXd::Zero(J);
  for (int k = 0; k < K; ++k) {
    for (int j = 0; j < J; ++j) {
      double squared = 0.0;
      for (int d = 0; d < 3; ++d) {
        const double e = estimate.frames[k].positions_m(d, j) - truth.frames[k].positions_m(d, j);
        squared += e * e;
      }
      squares += squared;
      distances += std::sqrt(squared);
      joint_squares[j] += squared;
      joint_distances[j] += std::sqrt(squared);
    }
  }
  EXPECT_EQ(errors->frame_count, K);
  EXPECT_EQ(errors->joint_count, J);
  EXPECT_NEAR(errors->per_coordinate_rmse_m, std::sqrt(squares / (3.0 * J * K)), 1e-12);
  EXPECT_NEAR(errors->rms_3d_m, std::sqrt(squares / (J * K)), 1e-12);
  EXPECT_NEAR(errors->mpjpe_m, distances / (J * K), 1e-12);
  EXPECT_TRUE(
      MatricesNear(errors->per_joint_rmse_m, (joint_squares / (3.0 * K)).cwiseSqrt(), 1e-12));
  EXPECT_TRUE(MatricesNear(errors->per_joint_mpjpe_m, joint_distances / K, 1e-12));
}

TEST(ComparePositions, OneKnownErrorGivesTheHandComputedValues) {
  // One frame, two joints: errors (3, 4, 0) cm and 0. Σe² = 25 cm², Σ‖e‖ = 5 cm.
  motion::Recording truth{*skeleton::Skeleton::Create("pair", {"A", "B"}, {-1, 0}), {}, 30.0, "t"};
  truth.frames.push_back(motion::Frame::Zero(2, 0));
  motion::Recording estimate = truth;
  estimate.frames[0].positions_m.col(0) << 0.03, 0.04, 0.0;
  absl::StatusOr<PositionErrors> errors = ComparePositions(estimate, truth);
  ASSERT_THAT(errors, IsOk());
  EXPECT_NEAR(errors->per_coordinate_rmse_m, std::sqrt(0.0025 / 6.0), 1e-15);
  EXPECT_NEAR(errors->rms_3d_m, std::sqrt(0.0025 / 2.0), 1e-15);
  EXPECT_NEAR(errors->mpjpe_m, 0.05 / 2.0, 1e-15);
  EXPECT_NEAR(errors->per_joint_rmse_m[0], std::sqrt(0.0025 / 3.0), 1e-15);
  EXPECT_NEAR(errors->per_joint_mpjpe_m[0], 0.05, 1e-15);
  EXPECT_EQ(errors->per_joint_mpjpe_m[1], 0.0);
}

TEST(ComparePositions, IidGaussianNoiseGivesTheClosedFormsOfAlgorithmsSection6) {
  // σ = 7 cm on n = J·K = 21·6000 joint-frames. Closed forms: per-coordinate
  // RMSE = σ (SE σ/sqrt(2·3n)), 3-D RMS = √3σ exactly √3 × the first, MPJPE =
  // 2·sqrt(2/π)σ (χ₃ has variance 3 − 8/π, so SE σ·sqrt((3 − 8/π)/n)).
  const double sigma_m = 0.07;
  const motion::Recording truth = WalkAt30Hz(200.0);
  const motion::Recording estimate = WithGaussianNoise(truth, sigma_m, 2);
  absl::StatusOr<PositionErrors> errors = ComparePositions(estimate, truth);
  ASSERT_THAT(errors, IsOk());
  const double n = static_cast<double>(truth.skeleton.joint_count()) * truth.frame_count();
  EXPECT_NEAR(errors->per_coordinate_rmse_m, sigma_m, 4.0 * sigma_m / std::sqrt(6.0 * n));
  EXPECT_NEAR(errors->rms_3d_m, std::sqrt(3.0) * errors->per_coordinate_rmse_m, 1e-12);
  EXPECT_NEAR(errors->mpjpe_m, 2.0 * std::sqrt(2.0 / kPi) * sigma_m,
              4.0 * sigma_m * std::sqrt((3.0 - 8.0 / kPi) / n));
  // σ = 7 cm: 7.00 / 12.12 / 11.17 cm (algorithms.md §6).
  EXPECT_NEAR(errors->rms_3d_m, 0.1212, 0.001);
  EXPECT_NEAR(errors->mpjpe_m, 0.1117, 0.001);
}

TEST(PositionErrorAccumulator, AgreesWithComparePositions) {
  const motion::Recording truth = WalkAt30Hz(4.0);
  const motion::Recording estimate = WithGaussianNoise(truth, 0.03, 3);
  PositionErrorAccumulator accumulator(truth.skeleton.joint_count());
  EXPECT_THAT(accumulator.Result(),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("no frames")));
  for (int k = 0; k < truth.frame_count(); ++k) {
    ASSERT_THAT(accumulator.Add(estimate.frames[k].positions_m, truth.frames[k].positions_m),
                IsOk());
  }
  absl::StatusOr<PositionErrors> streamed = accumulator.Result();
  absl::StatusOr<PositionErrors> batch = ComparePositions(estimate, truth);
  ASSERT_THAT(streamed, IsOk());
  ASSERT_THAT(batch, IsOk());
  EXPECT_EQ(streamed->frame_count, batch->frame_count);
  EXPECT_EQ(accumulator.frame_count(), truth.frame_count());
  EXPECT_NEAR(streamed->per_coordinate_rmse_m, batch->per_coordinate_rmse_m, 1e-12);
  EXPECT_NEAR(streamed->rms_3d_m, batch->rms_3d_m, 1e-12);
  EXPECT_NEAR(streamed->mpjpe_m, batch->mpjpe_m, 1e-12);
  EXPECT_TRUE(MatricesNear(streamed->per_joint_rmse_m, batch->per_joint_rmse_m, 1e-12));
  EXPECT_TRUE(MatricesNear(streamed->per_joint_mpjpe_m, batch->per_joint_mpjpe_m, 1e-12));
}

TEST(ComparePositions, RejectsRecordingsThatCannotBeCompared) {
  const motion::Recording truth = WalkAt30Hz(1.0);
  motion::Recording shorter = truth;
  shorter.frames.pop_back();
  EXPECT_THAT(ComparePositions(shorter, truth),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frames")));
  synth::WalkOptions lower6;
  lower6.skeleton = "lower6";
  lower6.duration_s = 1.0;
  lower6.rate_hz = 30.0;
  EXPECT_THAT(ComparePositions(*synth::Walk(lower6), truth),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("lower6")));
  motion::Recording misshapen = truth;
  misshapen.frames[3].positions_m = motion::Positions::Zero(3, 20);
  EXPECT_THAT(ComparePositions(misshapen, truth),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("estimate frame 3")));
  motion::Recording empty = truth;
  empty.frames.clear();
  EXPECT_THAT(ComparePositions(empty, empty),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no frames")));
  PositionErrorAccumulator accumulator(21);
  EXPECT_THAT(accumulator.Add(motion::Positions::Zero(3, 21), motion::Positions::Zero(3, 6)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("truth frame 0")));
}

}  // namespace
}  // namespace mocap::metrics
