#include "core/filters/noise_estimator.h"

#include <cmath>
#include <random>

#include "core/filters/filter_bank.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/filters/filter_test_util.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::filters::testing::MakeSineTake;
using ::mocap::filters::testing::PerCoordinateRmse;
using ::mocap::filters::testing::SineTakeOptions;
using ::mocap::filters::testing::SyntheticTake;
using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kDt = 1.0 / 30.0;

AdaptiveNoiseOptions On(double window_s) {
  AdaptiveNoiseOptions options;
  options.measurement = true;
  options.window_s = window_s;
  return options;
}

// Feeds z(k·Δt) + N(0, σ²) per axis for `frames` frames.
template <typename Signal>
NoiseEstimate Estimate(const AdaptiveNoiseOptions& options, double start_sigma_m, double sigma_m,
                       int frames, Signal signal, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  NoiseEstimate estimate =
      InitialNoiseEstimate(Eigen::Vector3d::Constant(start_sigma_m * start_sigma_m));
  for (int k = 0; k < frames; ++k) {
    Eigen::Vector3d z = signal(k * kDt);
    for (int i = 0; i < 3; ++i) z[i] += noise(rng);
    ObserveNoise(options, z, kDt, /*measured=*/true, estimate);
  }
  return estimate;
}

TEST(NoiseEstimator, LearnsTheSigmaOfWhiteNoiseOnAStillJoint) {
  // 3000 frames, a window longer than the run: the running mean of 2997
  // samples of e²/20. Its relative SD is √(2·2.31/2997) = 3.9 % on σ² (the
  // overlapping differences' squares correlate, ρ² = 0.5625, 0.09, 0.0025:
  // 1 + 2·Σρ² = 2.31), so ~2 % on σ; 10 % is five SDs.
  for (uint64_t seed : {1u, 2u, 3u}) {
    for (double sigma : {0.005, 0.07}) {
      const NoiseEstimate estimate = Estimate(
          On(1000.0), /*start_sigma_m=*/0.02, sigma, 3000,
          [](double) { return Eigen::Vector3d(0.1, 1.0, 2.5); }, seed);
      EXPECT_EQ(estimate.samples, 2997);
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(std::sqrt(estimate.variance_m2[i]), sigma, 0.1 * sigma)
            << "seed " << seed << " axis " << i;
      }
    }
  }
}

TEST(NoiseEstimator, MotionUpToConstantAccelerationAddsNothing) {
  // The third difference of a quadratic is 0 (closed form), so a noise-free
  // joint accelerating at 9.81 m/s² drives σ̂ to its lower bound, and with
  // noise the estimate equals that of a still joint with the same noise.
  const auto falling = [](double t) { return Eigen::Vector3d(1.5 * t, 0.3 - 4.905 * t * t, 2.0); };
  const NoiseEstimate clean = Estimate(On(2.0), 0.02, 0.0, 600, falling, 1);
  EXPECT_NEAR(std::sqrt(clean.variance_m2.maxCoeff()), 0.001, 1e-12);  // min_sigma_m
  const NoiseEstimate moving = Estimate(On(2.0), 0.02, 0.01, 600, falling, 4);
  const NoiseEstimate still = Estimate(
      On(2.0), 0.02, 0.01, 600, [](double) { return Eigen::Vector3d(0.0, 0.3, 2.0); }, 4);
  EXPECT_TRUE(moving.variance_m2.isApprox(still.variance_m2, 1e-6))
      << moving.variance_m2.transpose() << " vs " << still.variance_m2.transpose();
}

TEST(NoiseEstimator, AGlitchMovesTheEstimateByAtMostItsClip) {
  // One 1 m jump on a still joint of σ = 1 cm: each of the four differences
  // it enters is clipped at 9 σ̂², so σ̂² grows by at most a factor
  // (1 + 9λ/κ)⁴ with λ = 1/60 (2 s at 30 Hz), i.e. ≤ 1.75.
  AdaptiveNoiseOptions options = On(2.0);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0.0, 0.01);
  NoiseEstimate estimate = InitialNoiseEstimate(Eigen::Vector3d::Constant(1e-4));
  double before = 0.0;
  for (int k = 0; k < 400; ++k) {
    Eigen::Vector3d z(noise(rng), noise(rng), noise(rng));
    if (k == 300) {
      before = estimate.variance_m2[0];
      z[0] += 1.0;
    }
    ObserveNoise(options, z, kDt, true, estimate);
    if (k == 304) {
      EXPECT_LE(estimate.variance_m2[0], 1.75 * before);
    }
  }
  // Back at σ = 1 cm within 30 % (60-sample window, 95 samples after).
  EXPECT_NEAR(std::sqrt(estimate.variance_m2[0]), 0.01, 0.003);
}

TEST(NoiseEstimator, TakesSamplesOnlyFromFourConsecutiveEvenlySpacedMeasurements) {
  AdaptiveNoiseOptions options = On(2.0);
  NoiseEstimate estimate = InitialNoiseEstimate(Eigen::Vector3d::Constant(1e-4));
  const Eigen::Vector3d z = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) ObserveNoise(options, z, kDt, true, estimate);
  EXPECT_EQ(estimate.samples, 0);
  ObserveNoise(options, z, kDt, true, estimate);
  EXPECT_EQ(estimate.samples, 1);
  // A frame without the joint restarts the run: three more before a sample.
  ObserveNoise(options, z, kDt, false, estimate);
  for (int k = 0; k < 3; ++k) ObserveNoise(options, z, kDt, true, estimate);
  EXPECT_EQ(estimate.samples, 1);
  ObserveNoise(options, z, kDt, true, estimate);
  EXPECT_EQ(estimate.samples, 2);
  // A step 20 % longer than the others (a dropped frame's timing) is skipped
  // until it leaves the last three steps; 5 % is taken.
  ObserveNoise(options, z, 1.2 * kDt, true, estimate);
  ObserveNoise(options, z, kDt, true, estimate);
  ObserveNoise(options, z, kDt, true, estimate);
  EXPECT_EQ(estimate.samples, 2);
  ObserveNoise(options, z, 1.05 * kDt, true, estimate);
  EXPECT_EQ(estimate.samples, 3);
}

TEST(NoiseEstimator, OptionsAreValidated) {
  AdaptiveNoiseOptions options;
  EXPECT_THAT(options.Validate(), IsOk());
  options.window_s = 0.0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("window_s")));
  options = {};
  options.prior_samples = -1.0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("prior_samples")));
  options = {};
  options.min_sigma_m = 0.2;
  options.max_sigma_m = 0.1;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bounds")));
  FilterBank::Options bank;
  bank.adaptive_noise.max_sigma_m = std::nan("");
  EXPECT_THAT(FilterBank::Create(6, bank).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bounds")));
}

std::vector<motion::Positions> RunBank(const FilterBank& bank, const motion::Recording& recording,
                                       BankState* final_state = nullptr) {
  BankState state = bank.InitialState();
  std::vector<motion::Positions> out;
  for (const motion::Frame& frame : recording.frames) {
    EXPECT_THAT(bank.Step(frame, state), IsOk());
    out.push_back(FilteredPositions(state));
  }
  if (final_state != nullptr) *final_state = state;
  return out;
}

TEST(FilterBank, ALearnedNoiseFollowsASensorQuieterThanItsStartingSigma) {
  // A sensor of σ = 1 cm filtered by a bank told 7 cm (the paper's AWGN):
  // fixed, it trusts the model too much and lags the 0.5 Hz, 30 cm motion;
  // learning R per joint it ends near 1 cm and tracks closer. Seeds 1–3.
  for (uint64_t seed : {1u, 2u, 3u}) {
    SineTakeOptions take_options;
    take_options.seed = seed;
    take_options.frame_count = 600;
    take_options.noise_sigma_m = 0.01;
    const SyntheticTake take = MakeSineTake(take_options);
    FilterBank::Options options;
    options.method = FilterMethod::kKalman;
    options.model.process_noise = 50.0;
    const double fixed = PerCoordinateRmse(RunBank(*FilterBank::Create(6, options), take.recording),
                                           take.truth, 120);
    options.adaptive_noise.measurement = true;
    BankState state;
    const double learned = PerCoordinateRmse(
        RunBank(*FilterBank::Create(6, options), take.recording, &state), take.truth, 120);
    EXPECT_LT(learned, 0.8 * fixed) << "seed " << seed << ": fixed " << fixed;
    for (const JointState& joint : state.joints) {
      EXPECT_NEAR(std::sqrt(joint.noise.variance_m2.mean()), 0.01, 0.004) << "seed " << seed;
    }
  }
}

TEST(FilterBank, WithoutLearningTheNoiseEstimateStaysAtItsStart) {
  SineTakeOptions take_options;
  const SyntheticTake take = MakeSineTake(take_options);
  FilterBank::Options options;
  BankState state;
  RunBank(*FilterBank::Create(6, options), take.recording, &state);
  for (const JointState& joint : state.joints) {
    EXPECT_EQ(joint.noise.samples, 0);
    EXPECT_EQ(joint.noise.variance_m2, options.measurement_noise.variances_m2);
  }
}

}  // namespace
}  // namespace mocap::filters
