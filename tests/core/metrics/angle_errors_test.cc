#include "core/metrics/angle_errors.h"

#include <cmath>
#include <limits>
#include <random>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::metrics {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// K×A angles in degrees: a gait-like curve per angle, the estimate with
// N(0, σ²) added and a few NaN/inf holes on either side.
struct AnglePair {
  Eigen::MatrixXd estimate_deg;
  Eigen::MatrixXd truth_deg;
};

AnglePair MakeAngles(int frame_count, int angle_count, double sigma_deg, uint64_t seed) {
  std::mt19937_64 engine(seed);
  std::normal_distribution<double> noise(0.0, sigma_deg);
  AnglePair pair{Eigen::MatrixXd(frame_count, angle_count),
                 Eigen::MatrixXd(frame_count, angle_count)};
  for (int k = 0; k < frame_count; ++k) {
    for (int a = 0; a < angle_count; ++a) {
      pair.truth_deg(k, a) = 20.0 * std::sin(0.1 * k + a);
      pair.estimate_deg(k, a) = pair.truth_deg(k, a) + noise(engine);
    }
  }
  return pair;
}

TEST(CompareAngles, MatchesANaiveLoopAndCountsTheSkippedPairs) {
  AnglePair pair = MakeAngles(300, 6, 3.0, 1);
  pair.estimate_deg(10, 0) = kNaN;
  pair.truth_deg(11, 0) = kNaN;
  pair.estimate_deg(12, 0) = kInf;
  pair.truth_deg(40, 3) = -kInf;
  pair.estimate_deg(41, 3) = kNaN;
  pair.truth_deg(41, 3) = kNaN;  // both NaN: one pair, skipped once
  absl::StatusOr<AngleErrors> errors = CompareAngles(pair.estimate_deg, pair.truth_deg);
  ASSERT_THAT(errors, IsOk());
  // Independent computation: per angle, a loop over the finite pairs.
  double sum_rmse = 0.0;
  for (int a = 0; a < 6; ++a) {
    double squares = 0.0;
    int used = 0;
    for (int k = 0; k < 300; ++k) {
      const double e = pair.estimate_deg(k, a), t = pair.truth_deg(k, a);
      if (std::isnan(e) || std::isnan(t) || std::isinf(e) || std::isinf(t)) continue;
      squares += (e - t) * (e - t);
      ++used;
    }
    EXPECT_NEAR(errors->rmse_deg[a], std::sqrt(squares / used), 1e-12) << "angle " << a;
    EXPECT_EQ(errors->counted[a], used);
    sum_rmse += std::sqrt(squares / used);
  }
  EXPECT_EQ(errors->skipped[0], 3);
  EXPECT_EQ(errors->skipped[3], 2);
  EXPECT_EQ(errors->skipped[1], 0);
  EXPECT_EQ(errors->frame_count, 300);
  EXPECT_EQ(errors->angle_count, 6);
  EXPECT_NEAR(errors->mean_rmse_deg, sum_rmse / 6.0, 1e-12);
}

TEST(CompareAngles, GaussianAngleNoiseGivesItsSigma) {
  // RMSE of n i.i.d. N(0, σ²) differences: σ, SE σ/√(2n).
  const double sigma_deg = 2.0;
  const AnglePair pair = MakeAngles(20000, 2, sigma_deg, 2);
  absl::StatusOr<AngleErrors> errors = CompareAngles(pair.estimate_deg, pair.truth_deg);
  ASSERT_THAT(errors, IsOk());
  for (int a = 0; a < 2; ++a) {
    EXPECT_NEAR(errors->rmse_deg[a], sigma_deg, 4.0 * sigma_deg / std::sqrt(2.0 * 20000));
  }
}

TEST(CompareAngles, AnAngleWithoutPairsIsNaNAndLeftOutOfTheMean) {
  AnglePair pair = MakeAngles(50, 3, 1.0, 3);
  pair.truth_deg.col(1).setConstant(kNaN);
  absl::StatusOr<AngleErrors> errors = CompareAngles(pair.estimate_deg, pair.truth_deg);
  ASSERT_THAT(errors, IsOk());
  EXPECT_TRUE(std::isnan(errors->rmse_deg[1]));
  EXPECT_EQ(errors->counted[1], 0);
  EXPECT_EQ(errors->skipped[1], 50);
  EXPECT_NEAR(errors->mean_rmse_deg, 0.5 * (errors->rmse_deg[0] + errors->rmse_deg[2]), 1e-12);
  pair.truth_deg.setConstant(kNaN);
  EXPECT_TRUE(std::isnan(CompareAngles(pair.estimate_deg, pair.truth_deg)->mean_rmse_deg));
}

TEST(AngleErrorAccumulator, AgreesWithCompareAngles) {
  AnglePair pair = MakeAngles(400, 6, 4.0, 4);
  pair.estimate_deg(7, 2) = kNaN;
  pair.truth_deg(8, 5) = kInf;
  AngleErrorAccumulator accumulator(6);
  EXPECT_THAT(accumulator.Result(),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("no frames")));
  for (int k = 0; k < 400; ++k) {
    ASSERT_THAT(
        accumulator.Add(pair.estimate_deg.row(k).transpose(), pair.truth_deg.row(k).transpose()),
        IsOk());
  }
  absl::StatusOr<AngleErrors> streamed = accumulator.Result();
  absl::StatusOr<AngleErrors> batch = CompareAngles(pair.estimate_deg, pair.truth_deg);
  ASSERT_THAT(streamed, IsOk());
  ASSERT_THAT(batch, IsOk());
  EXPECT_EQ(streamed->frame_count, batch->frame_count);
  EXPECT_TRUE(MatricesNear(streamed->rmse_deg, batch->rmse_deg, 1e-12));
  EXPECT_EQ(streamed->counted, batch->counted);
  EXPECT_EQ(streamed->skipped, batch->skipped);
  EXPECT_NEAR(streamed->mean_rmse_deg, batch->mean_rmse_deg, 1e-12);
}

TEST(CompareAngles, RejectsMismatchedShapesAndNoFrames) {
  EXPECT_THAT(CompareAngles(Eigen::MatrixXd::Zero(10, 6), Eigen::MatrixXd::Zero(10, 5)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("10x6")));
  EXPECT_THAT(CompareAngles(Eigen::MatrixXd::Zero(0, 6), Eigen::MatrixXd::Zero(0, 6)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no frames")));
  AngleErrorAccumulator accumulator(6);
  EXPECT_THAT(accumulator.Add(Eigen::VectorXd::Zero(6), Eigen::VectorXd::Zero(4)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("expected 6")));
}

}  // namespace
}  // namespace mocap::metrics
