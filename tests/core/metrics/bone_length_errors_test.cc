#include "core/metrics/bone_length_errors.h"

#include <cmath>
#include <random>

#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"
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

motion::Recording NoisyWalk(double sigma_m, uint64_t seed, motion::Recording* truth = nullptr) {
  synth::WalkOptions options;
  options.skeleton = "lower6";
  options.duration_s = 5.0;
  options.rate_hz = 30.0;
  motion::Recording clean = *synth::Walk(options);
  std::mt19937_64 engine(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  motion::Recording estimate = clean;
  for (motion::Frame& frame : estimate.frames) {
    for (int j = 0; j < frame.positions_m.cols(); ++j) {
      for (int d = 0; d < 3; ++d) frame.positions_m(d, j) += noise(engine);
    }
  }
  if (truth != nullptr) *truth = clean;
  return estimate;
}

// Two joints 1 m apart along x, the bone stretching by ±a on alternate frames.
motion::Recording AlternatingBone(double amplitude_m, int frame_count) {
  motion::Recording recording{
      *skeleton::Skeleton::Create("pair", {"A", "B"}, {-1, 0}), {}, 30.0, "test"};
  for (int k = 0; k < frame_count; ++k) {
    motion::Frame frame = motion::Frame::Zero(2, motion::UniformTimeUs(k, 30.0));
    frame.positions_m(0, 1) = 1.0 + (k % 2 == 0 ? amplitude_m : -amplitude_m);
    recording.frames.push_back(frame);
  }
  return recording;
}

TEST(CompareBoneLengths, MatchesANaiveLoopOverBonesAndFrames) {
  const motion::Recording estimate = NoisyWalk(0.04, 1);
  const Eigen::VectorXd reference_m =
      (Eigen::VectorXd(5) << 0.2, 0.43, 0.43, 0.18, 0.43).finished();
  absl::StatusOr<BoneLengthErrors> errors = CompareBoneLengths(estimate, reference_m);
  ASSERT_THAT(errors, IsOk());
  // Independent computation: lengths from the joint coordinates, then the
  // two-pass mean and population SD, term by term.
  const int K = estimate.frame_count();
  const int M = estimate.skeleton.bone_count();
  double squares = 0.0, absolutes = 0.0, sum_sd = 0.0;
  for (int m = 0; m < M; ++m) {
    const skeleton::Bone& bone = estimate.skeleton.bones()[m];
    std::vector<double> lengths;
    for (const motion::Frame& frame : estimate.frames) {
      double squared = 0.0;
      for (int d = 0; d < 3; ++d) {
        const double delta = frame.positions_m(d, bone.child) - frame.positions_m(d, bone.parent);
        squared += delta * delta;
      }
      lengths.push_back(std::sqrt(squared));
    }
    double mean = 0.0;
    for (double length : lengths) mean += length / K;
    double deviation = 0.0, bone_squares = 0.0;
    for (double length : lengths) {
      deviation += (length - mean) * (length - mean);
      bone_squares += (length - reference_m[m]) * (length - reference_m[m]);
      absolutes += std::abs(length - reference_m[m]);
    }
    squares += bone_squares;
    sum_sd += std::sqrt(deviation / K);
    EXPECT_NEAR(errors->mean_m[m], mean, 1e-12) << bone.name;
    EXPECT_NEAR(errors->sd_m[m], std::sqrt(deviation / K), 1e-12) << bone.name;
    EXPECT_NEAR(errors->per_bone_rmse_m[m], std::sqrt(bone_squares / K), 1e-12) << bone.name;
  }
  EXPECT_EQ(errors->frame_count, K);
  EXPECT_EQ(errors->bone_count, M);
  EXPECT_NEAR(errors->rmse_m, std::sqrt(squares / (M * K)), 1e-12);
  EXPECT_NEAR(errors->mean_absolute_error_m, absolutes / (M * K), 1e-12);
  EXPECT_NEAR(errors->mean_sd_m, sum_sd / M, 1e-12);
  EXPECT_TRUE(MatricesNear(errors->reference_m, reference_m, 0.0));
}

TEST(CompareBoneLengths, AlternatingBoneHasTheClosedFormMeanSdAndRmse) {
  // L(k) = 1 ± a on alternate frames (K even): mean 1, population SD a;
  // against 1: RMSE a, MAE a; against 1 + a: RMSE sqrt((0 + 4a²)/2) = √2·a.
  const double a = 0.02;
  const motion::Recording bone = AlternatingBone(a, 100);
  absl::StatusOr<BoneLengthErrors> centred =
      CompareBoneLengths(bone, Eigen::VectorXd::Constant(1, 1.0));
  absl::StatusOr<BoneLengthErrors> offset =
      CompareBoneLengths(bone, Eigen::VectorXd::Constant(1, 1.0 + a));
  ASSERT_THAT(centred, IsOk());
  ASSERT_THAT(offset, IsOk());
  EXPECT_NEAR(centred->mean_m[0], 1.0, 1e-12);
  EXPECT_NEAR(centred->sd_m[0], a, 1e-12);
  EXPECT_NEAR(centred->rmse_m, a, 1e-12);
  EXPECT_NEAR(centred->mean_absolute_error_m, a, 1e-12);
  EXPECT_NEAR(offset->rmse_m, std::sqrt(2.0) * a, 1e-12);
  EXPECT_NEAR(offset->sd_m[0], a, 1e-12);  // the SD does not see the reference
}

TEST(CompareBoneLengths, DefaultsToTheTruthsFrameZeroLengths) {
  motion::Recording truth;
  const motion::Recording estimate = NoisyWalk(0.02, 2, &truth);
  absl::StatusOr<BoneLengthErrors> by_truth = CompareBoneLengths(estimate, truth);
  absl::StatusOr<BoneLengthErrors> by_lengths = CompareBoneLengths(
      estimate, motion::BoneLengths(truth.skeleton, truth.frames[0].positions_m));
  ASSERT_THAT(by_truth, IsOk());
  ASSERT_THAT(by_lengths, IsOk());
  EXPECT_TRUE(MatricesNear(by_truth->reference_m, by_lengths->reference_m, 0.0));
  EXPECT_EQ(by_truth->rmse_m, by_lengths->rmse_m);
  // The synthetic walk's own bones are rigid: zero error and zero SD.
  absl::StatusOr<BoneLengthErrors> rigid = CompareBoneLengths(truth, truth);
  ASSERT_THAT(rigid, IsOk());
  EXPECT_LT(rigid->rmse_m, 1e-9);
  EXPECT_LT(rigid->sd_m.maxCoeff(), 1e-9);
  EXPECT_GT(by_truth->rmse_m, 0.01);  // and the noisy estimate is not
}

TEST(BoneLengthAccumulator, AgreesWithCompareBoneLengths) {
  motion::Recording truth;
  const motion::Recording estimate = NoisyWalk(0.05, 3, &truth);
  const Eigen::VectorXd reference_m =
      motion::BoneLengths(truth.skeleton, truth.frames[0].positions_m);
  absl::StatusOr<BoneLengthAccumulator> accumulator =
      BoneLengthAccumulator::Create(estimate.skeleton, reference_m);
  ASSERT_THAT(accumulator, IsOk());
  EXPECT_THAT(accumulator->Result(),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("no frames")));
  for (const motion::Frame& frame : estimate.frames)
    ASSERT_THAT(accumulator->Add(frame.positions_m), IsOk());
  absl::StatusOr<BoneLengthErrors> streamed = accumulator->Result();
  absl::StatusOr<BoneLengthErrors> batch = CompareBoneLengths(estimate, truth);
  ASSERT_THAT(streamed, IsOk());
  ASSERT_THAT(batch, IsOk());
  EXPECT_EQ(streamed->frame_count, batch->frame_count);
  EXPECT_NEAR(streamed->rmse_m, batch->rmse_m, 1e-12);
  EXPECT_NEAR(streamed->mean_absolute_error_m, batch->mean_absolute_error_m, 1e-12);
  EXPECT_NEAR(streamed->mean_sd_m, batch->mean_sd_m, 1e-12);
  EXPECT_TRUE(MatricesNear(streamed->mean_m, batch->mean_m, 1e-12));
  EXPECT_TRUE(MatricesNear(streamed->sd_m, batch->sd_m, 1e-12));
  EXPECT_TRUE(MatricesNear(streamed->per_bone_rmse_m, batch->per_bone_rmse_m, 1e-12));
}

TEST(BoneLengthAccumulator, WelfordSdStaysExactFarFromTheOrigin) {
  // A 1 km bone wobbling by ±1 µm over K = 1000 frames: the naive variance
  // Σx²/K − (Σx/K)² subtracts two numbers near 1e6 m² whose ulp (1.2e-10 m²)
  // is a hundred times the variance a² = 1e-12 m². The closed form is
  // SD = RMSE = a.
  const double a = 1e-6;
  motion::Recording bone = AlternatingBone(a, 1000);
  for (motion::Frame& frame : bone.frames) frame.positions_m(0, 1) += 999.0;
  absl::StatusOr<BoneLengthAccumulator> accumulator =
      BoneLengthAccumulator::Create(bone.skeleton, Eigen::VectorXd::Constant(1, 1000.0));
  ASSERT_THAT(accumulator, IsOk());
  for (const motion::Frame& frame : bone.frames)
    ASSERT_THAT(accumulator->Add(frame.positions_m), IsOk());
  absl::StatusOr<BoneLengthErrors> errors = accumulator->Result();
  ASSERT_THAT(errors, IsOk());
  EXPECT_NEAR(errors->sd_m[0], a, 1e-10);
  EXPECT_NEAR(errors->rmse_m, a, 1e-10);
  double sum = 0.0, sum_squares = 0.0;  // the naive form, for contrast
  for (const motion::Frame& frame : bone.frames) {
    const double length = frame.positions_m(0, 1);
    sum += length;
    sum_squares += length * length;
  }
  const double naive_variance = sum_squares / 1000.0 - (sum / 1000.0) * (sum / 1000.0);
  EXPECT_GT(std::abs(naive_variance - a * a), 0.5 * a * a);
}

TEST(CompareBoneLengths, RejectsBadReferencesAndEmptyRecordings) {
  const motion::Recording estimate = NoisyWalk(0.01, 4);
  EXPECT_THAT(CompareBoneLengths(estimate, Eigen::VectorXd::Ones(4)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("5 bones")));
  Eigen::VectorXd with_nan = Eigen::VectorXd::Ones(5);
  with_nan[2] = std::nan("");
  EXPECT_THAT(CompareBoneLengths(estimate, with_nan),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("finite: no")));
  EXPECT_THAT(BoneLengthAccumulator::Create(estimate.skeleton, Eigen::VectorXd::Ones(6)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("6 values")));
  motion::Recording empty = estimate;
  empty.frames.clear();
  EXPECT_THAT(CompareBoneLengths(empty, Eigen::VectorXd::Ones(5)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no frames")));
  motion::Recording shorter = estimate;
  shorter.frames.pop_back();
  EXPECT_THAT(CompareBoneLengths(shorter, estimate),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frames")));
}

}  // namespace
}  // namespace mocap::metrics
