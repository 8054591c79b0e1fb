#include "core/filters/filter_bank.h"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "core/filters/rts_smoother.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/filters/filter_test_util.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::filters::testing::IsSymmetricPositiveDefinite;
using ::mocap::filters::testing::MakeSineTake;
using ::mocap::filters::testing::PerCoordinateRmse;
using ::mocap::filters::testing::PositionsOf;
using ::mocap::filters::testing::SineTakeOptions;
using ::mocap::filters::testing::SyntheticTake;
using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr FilterMethod kAllMethods[] = {FilterMethod::kKalman, FilterMethod::kExtended,
                                        FilterMethod::kUnscented, FilterMethod::kTobit};

std::vector<motion::Positions> RunBank(const FilterBank& bank, const motion::Recording& recording) {
  absl::StatusOr<motion::Recording> filtered = FilterRecording(bank, recording);
  EXPECT_THAT(filtered, IsOk());
  return filtered.ok() ? PositionsOf(*filtered) : std::vector<motion::Positions>{};
}

FilterBank MakeBank(int joint_count, FilterMethod method, FilterBank::Options options = {}) {
  options.method = method;
  absl::StatusOr<FilterBank> bank = FilterBank::Create(joint_count, options);
  EXPECT_THAT(bank, IsOk());
  return *bank;
}

double MaxAbsDifference(const std::vector<motion::Positions>& a,
                        const std::vector<motion::Positions>& b) {
  double worst = 0.0;
  for (size_t k = 0; k < a.size(); ++k)
    worst = std::max(worst, (a[k] - b[k]).cwiseAbs().maxCoeff());
  return worst;
}

TEST(FilterBank, EveryMethodEqualsTheKalmanFilterWhenNothingIsCensored) {
  SineTakeOptions take_options;
  take_options.seed = 21;
  take_options.spike_probability = 0.05;
  const SyntheticTake take = MakeSineTake(take_options);
  // (a) The window never fills: the band stays infinite (algorithms.md §1.5 item 5).
  FilterBank::Options never_full;
  never_full.velocity_window_frames = take_options.frame_count + 1;
  // (b) A full window but a band of ±10⁴σ: nothing is ever clipped.
  FilterBank::Options huge_band;
  huge_band.band_margin_sigmas = 1e4;
  for (const FilterBank::Options& options : {never_full, huge_band}) {
    const std::vector<motion::Positions> kf =
        RunBank(MakeBank(6, FilterMethod::kKalman, options), take.recording);
    for (const FilterMethod method : kAllMethods) {
      const FilterBank bank = MakeBank(6, method, options);
      EXPECT_LT(MaxAbsDifference(RunBank(bank, take.recording), kf), 1e-9)
          << "method " << static_cast<int>(method);
    }
  }
}

TEST(FilterBank, TobitBeatsKalmanOnSpikesOfFiftyCentimetres) {
  // algorithms.md §1.5 item 3: 30 fps, σ = 7 cm, sinusoidal motion, 5 % +50 cm
  // spikes, q = 50: the TKF with the 1σ-margin band is below the KF (toy: 6.55 vs 8.44 cm).
  for (uint64_t seed : {31u, 32u, 33u}) {
    SineTakeOptions take_options;
    take_options.seed = seed;
    take_options.frame_count = 600;
    take_options.spike_probability = 0.05;
    take_options.spike_m = 0.5;
    const SyntheticTake take = MakeSineTake(take_options);
    const double raw = PerCoordinateRmse(PositionsOf(take.recording), take.truth, 60);
    const double kf = PerCoordinateRmse(RunBank(MakeBank(6, FilterMethod::kKalman), take.recording),
                                        take.truth, 60);
    const double tkf = PerCoordinateRmse(RunBank(MakeBank(6, FilterMethod::kTobit), take.recording),
                                         take.truth, 60);
    EXPECT_LT(kf, raw) << "seed " << seed;
    EXPECT_LT(tkf, kf) << "seed " << seed << ": raw " << raw << " kf " << kf << " tkf " << tkf;
  }
}

TEST(FilterBank, DroppedAndJitteredFramesFollowTheirTimestamps) {
  // The same motion (a walk-like drift of 1.2 m/s plus a slow 3 cm sway),
  // without measurement noise, sampled uniformly at 30 Hz and with 25 % of the
  // frames dropped. With Δt from the timestamps both runs agree on the frames
  // both have (the CV model tracks this motion almost exactly); treating the
  // dropped take's frames as uniformly spaced, as a filter that used the
  // nominal rate would, does not.
  SineTakeOptions uniform_options;
  uniform_options.seed = 41;
  uniform_options.noise_sigma_m = 0.0;
  uniform_options.frame_count = 300;
  uniform_options.drift_mps = 1.2;
  uniform_options.amplitude_m = 0.03;
  uniform_options.frequency_hz = 0.3;
  SineTakeOptions dropped_options = uniform_options;
  dropped_options.drop_probability = 0.25;
  const SyntheticTake uniform = MakeSineTake(uniform_options);
  const SyntheticTake dropped = MakeSineTake(dropped_options);
  SineTakeOptions jittered_options = dropped_options;
  jittered_options.jitter_us = 3000.0;
  const SyntheticTake jittered = MakeSineTake(jittered_options);
  ASSERT_LT(dropped.recording.frame_count(), 260);

  for (const FilterMethod method : kAllMethods) {
    const FilterBank bank = MakeBank(6, method);
    const std::vector<motion::Positions> on_uniform = RunBank(bank, uniform.recording);
    const std::vector<motion::Positions> on_dropped = RunBank(bank, dropped.recording);
    motion::Recording renumbered = dropped.recording;
    for (int k = 0; k < renumbered.frame_count(); ++k) {
      renumbered.frames[k].capture_time_us = motion::UniformTimeUs(k, 30.0);
    }
    const std::vector<motion::Positions> on_renumbered = RunBank(bank, renumbered);
    double worst_dropped = 0.0, worst_renumbered = 0.0;
    size_t u = 0;
    for (int k = 0; k < dropped.recording.frame_count(); ++k) {
      while (uniform.recording.frames[u].capture_time_us <
             dropped.recording.frames[k].capture_time_us) {
        ++u;
      }
      ASSERT_EQ(uniform.recording.frames[u].capture_time_us,
                dropped.recording.frames[k].capture_time_us);
      if (dropped.recording.frames[k].capture_time_s() < 2.0) continue;  // after the transient
      worst_dropped =
          std::max(worst_dropped, (on_dropped[k] - on_uniform[u]).cwiseAbs().maxCoeff());
      worst_renumbered =
          std::max(worst_renumbered, (on_renumbered[k] - on_uniform[u]).cwiseAbs().maxCoeff());
    }
    const double uniform_rmse = PerCoordinateRmse(on_uniform, uniform.truth, 60);
    const double dropped_rmse = PerCoordinateRmse(on_dropped, dropped.truth, 45);
    const double renumbered_rmse = PerCoordinateRmse(on_renumbered, dropped.truth, 45);
    SCOPED_TRACE(::testing::Message()
                 << "method " << static_cast<int>(method) << ": worst |dropped − uniform| "
                 << worst_dropped << ", renumbered " << worst_renumbered << "; RMSE uniform "
                 << uniform_rmse << " dropped " << dropped_rmse << " renumbered "
                 << renumbered_rmse);
    if (method == FilterMethod::kKalman || method == FilterMethod::kExtended) {
      // Linear in effect (nothing is censored): the runs agree to a few mm.
      EXPECT_LT(worst_dropped, 0.005);
    }
    // The band of the UKF and TKF depends on Δt and |v_max| by design (eq. 7–8),
    // so their runs differ more; still far less than with the wrong Δt.
    EXPECT_LT(worst_dropped, 0.3 * worst_renumbered);
    EXPECT_LT(dropped_rmse, 0.015);
    EXPECT_LT(dropped_rmse, 0.6 * renumbered_rmse);
    // ±3 ms jitter on top, measured against the truth at each frame's own time.
    const double jittered_rmse =
        PerCoordinateRmse(RunBank(bank, jittered.recording), jittered.truth, 45);
    EXPECT_LT(jittered_rmse, dropped_rmse + 0.001);
  }
}

TEST(FilterBank, MissingJointsArePredictedOnlyAndCounted) {
  const FilterBank bank = MakeBank(3, FilterMethod::kTobit);
  BankState state = bank.InitialState();
  motion::Frame frame = motion::Frame::Zero(3, 0);
  frame.positions_m << 0.1, 0.2, 0.3, 1.0, 1.1, 1.2, 2.0, 2.1, 2.2;
  ASSERT_THAT(bank.Step(frame, state), IsOk());
  frame.capture_time_us = 33333;
  frame.positions_m.array() += 0.01;
  ASSERT_THAT(bank.Step(frame, state), IsOk());
  const BankState before = state;

  frame.capture_time_us = 66667;
  frame.confidence[0] = 0.0;                                           // lost by the sensor
  frame.positions_m(1, 1) = std::numeric_limits<double>::quiet_NaN();  // NaN
  frame.positions_m(2, 2) = 1e3;                                       // absurd
  ASSERT_THAT(bank.Step(frame, state), IsOk());
  const double dt = 0.033334;
  const ConstantVelocityModel& model = bank.model();
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(state.joints[j].counters.missing, 1) << "joint " << j;
    for (int i = 0; i < 3; ++i) {
      const AxisState predicted =
          PredictAxis(before.joints[j].axes[i], model.Transition(dt), model.ProcessNoise(dt));
      EXPECT_TRUE(MatricesNear(state.joints[j].axes[i].x, predicted.x, 1e-15));
      EXPECT_TRUE(MatricesNear(state.joints[j].axes[i].P, predicted.P, 1e-15));
    }
  }
  EXPECT_EQ(TotalCounters(state).missing, 3);
}

TEST(FilterBank, JointsInitialiseAtTheirFirstValidMeasurement) {
  const FilterBank bank = MakeBank(2, FilterMethod::kKalman);
  BankState state = bank.InitialState();
  motion::Frame frame = motion::Frame::Zero(2, 0);
  frame.positions_m << 0.5, 1.5, 0.6, 1.6, 0.7, 1.7;
  frame.confidence[1] = 0.0;
  ASSERT_THAT(bank.Step(frame, state), IsOk());
  EXPECT_TRUE(state.joints[0].initialized);
  EXPECT_TRUE(state.joints[0].restarted);
  EXPECT_FALSE(state.joints[1].initialized);
  EXPECT_TRUE(std::isnan(FilteredPositions(state)(0, 1)));
  EXPECT_TRUE(MatricesNear(FilteredPositions(state).col(0), Eigen::Vector3d(0.5, 0.6, 0.7), 0.0));
  // P0 = diag(σ², σ_v²) per axis (algorithms.md §1.5 item 5).
  EXPECT_TRUE(MatricesNear(state.joints[0].axes[0].P,
                           Eigen::Vector2d(0.0049, 4.0).asDiagonal().toDenseMatrix(), 1e-15));
  frame.capture_time_us = 33333;
  frame.confidence[1] = 1.0;
  ASSERT_THAT(bank.Step(frame, state), IsOk());
  EXPECT_FALSE(state.joints[0].restarted);
  EXPECT_TRUE(state.joints[1].restarted);
  EXPECT_TRUE(MatricesNear(state.joints[1].position_m(), Eigen::Vector3d(1.5, 1.6, 1.7), 0.0));
  EXPECT_EQ(state.joints[1].counters.missing, 1);
  EXPECT_TRUE(
      MatricesNear(state.joints[0].position_covariance_m2(),
                   Eigen::Vector3d(state.joints[0].axes[0].P(0, 0), state.joints[0].axes[1].P(0, 0),
                                   state.joints[0].axes[2].P(0, 0))
                       .asDiagonal()
                       .toDenseMatrix(),
                   0.0));
}

TEST(FilterBank, BandIsCentredOnThePreviousFilteredPositionWithWindowedSpeed) {
  // (7)–(8) as §1.5 resolves them, computed here from the bank's own history.
  SineTakeOptions take_options;
  take_options.seed = 51;
  take_options.frame_count = 120;
  take_options.joint_count = 2;
  const SyntheticTake take = MakeSineTake(take_options);
  FilterBank::Options options;
  options.velocity_window_frames = 20;
  options.band_margin_sigmas = 1.5;
  options.measurement_noise = MeasurementNoise::FromSigmas(Eigen::Vector3d(0.05, 0.07, 0.09));
  const FilterBank bank = MakeBank(2, FilterMethod::kTobit, options);
  BankState state = bank.InitialState();
  std::vector<Eigen::Vector3d> velocities;  // joint 1 after each frame
  int banded_frames = 0;
  for (int k = 0; k < take.recording.frame_count(); ++k) {
    const Eigen::Vector3d previous = state.joints[1].position_m();
    ASSERT_THAT(bank.Step(take.recording.frames[k], state), IsOk());
    const JointState& joint = state.joints[1];
    if (k < 20) {  // frames 0..19 fill the window: no censoring yet
      EXPECT_TRUE(std::isinf(joint.band_lower_m[0]) && std::isinf(joint.band_upper_m[2]));
    } else {
      ++banded_frames;
      for (int i = 0; i < 3; ++i) {
        double v_max = 0.0;
        for (int n = k - 20; n < k; ++n) v_max = std::max(v_max, std::abs(velocities[n][i]));
        const double half = v_max * state.last_dt_s + 1.5 * options.measurement_noise.sigmas_m()[i];
        EXPECT_NEAR(joint.band_lower_m[i], previous[i] - half, 1e-12);
        EXPECT_NEAR(joint.band_upper_m[i], previous[i] + half, 1e-12);
      }
    }
    velocities.push_back(joint.velocity_mps());
  }
  EXPECT_EQ(banded_frames, 100);
}

TEST(FilterBank, ReinitialisesAJointAfterMCoastingFrames) {
  // A joint at rest measured without noise: v̂ stays exactly 0, so with κ = 0
  // the band has zero width once the N = 10 window is full (after frame 9),
  // p_U = 0 and the axes coast; frames 10, 11, 12 coast and M = 3 re-initialises
  // at frame 12, which restarts the window: frames 22, 23, 24 again. So 25
  // frames give 6 coasting frames and 2 re-initialisations, for every banded method.
  for (const FilterMethod method :
       {FilterMethod::kExtended, FilterMethod::kUnscented, FilterMethod::kTobit}) {
    FilterBank::Options options;
    options.velocity_window_frames = 10;
    options.band_margin_sigmas = 0.0;
    options.reinitialise_after_coasting_frames = 3;
    const FilterBank bank = MakeBank(1, method, options);
    BankState state = bank.InitialState();
    for (int k = 0; k < 25; ++k) {
      motion::Frame frame = motion::Frame::Zero(1, motion::UniformTimeUs(k, 30.0));
      frame.positions_m.col(0) << 0.4, 0.9, 2.1;
      ASSERT_THAT(bank.Step(frame, state), IsOk());
      EXPECT_EQ(state.joints[0].restarted, k == 0 || k == 12 || k == 24)
          << "frame " << k << " method " << static_cast<int>(method);
    }
    EXPECT_EQ(state.joints[0].counters.coasting, 6) << "method " << static_cast<int>(method);
    EXPECT_EQ(state.joints[0].counters.reinitialised, 2) << "method " << static_cast<int>(method);
    EXPECT_TRUE(MatricesNear(state.joints[0].position_m(), Eigen::Vector3d(0.4, 0.9, 2.1), 0.0));
  }
}

TEST(FilterBank, ClipsAndCountsSpikesOutsideTheBand) {
  SineTakeOptions take_options;
  take_options.seed = 61;
  take_options.frame_count = 400;
  take_options.spike_probability = 0.05;
  const SyntheticTake take = MakeSineTake(take_options);
  const FilterBank tkf = MakeBank(6, FilterMethod::kTobit);
  BankState state = tkf.InitialState();
  for (const motion::Frame& frame : take.recording.frames)
    ASSERT_THAT(tkf.Step(frame, state), IsOk());
  const JointCounters total = TotalCounters(state);
  // ≈ 5 % of 6·350 banded joint-frames are spikes of 7σ; with noise alone a
  // measurement leaves the ±(|v_max|Δt + σ) band sometimes too.
  EXPECT_GT(total.censored, 6 * 350 * 5 / 100);
  EXPECT_LT(total.censored, 6 * 400);
  EXPECT_EQ(total.missing, 0);
  EXPECT_EQ(total.reinitialised, 0);
  // The KF never censors.
  const FilterBank kf = MakeBank(6, FilterMethod::kKalman);
  BankState kf_state = kf.InitialState();
  for (const motion::Frame& frame : take.recording.frames)
    ASSERT_THAT(kf.Step(frame, kf_state), IsOk());
  EXPECT_EQ(TotalCounters(kf_state).censored, 0);
}

TEST(FilterBank, CovariancesStaySymmetricPositiveDefiniteOverSeededTakes) {
  // One invariant over many seeded trials: every axis P and every P_j SPD,
  // for every method, through spikes, drops, jitter and missing joints.
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    SineTakeOptions take_options;
    take_options.seed = 1000 + seed;
    take_options.frame_count = 250;
    take_options.spike_probability = 0.05;
    take_options.drop_probability = 0.1;
    take_options.jitter_us = 2000.0;
    SyntheticTake take = MakeSineTake(take_options);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (motion::Frame& frame : take.recording.frames) {
      for (int j = 0; j < 6; ++j) {
        if (unit(rng) < 0.05) frame.confidence[j] = 0.0;
      }
    }
    for (const FilterMethod method : kAllMethods) {
      FilterBank::Options options;
      options.model.process_noise = seed % 3 == 0 ? 5.0 : 200.0;
      const FilterBank bank = MakeBank(6, method, options);
      BankState state = bank.InitialState();
      for (const motion::Frame& frame : take.recording.frames) {
        ASSERT_THAT(bank.Step(frame, state), IsOk());
        for (const JointState& joint : state.joints) {
          if (!joint.initialized) continue;
          for (const AxisState& axis : joint.axes) {
            ASSERT_TRUE(IsSymmetricPositiveDefinite(axis.P))
                << "seed " << seed << " method " << static_cast<int>(method);
          }
          ASSERT_TRUE(IsSymmetricPositiveDefinite(joint.position_covariance_m2()));
        }
      }
    }
  }
}

TEST(FilterBank, SetPositionsOverwritesPositionAndKeepsVelocityAndCovariance) {
  const SyntheticTake take = MakeSineTake(SineTakeOptions{});
  const FilterBank bank = MakeBank(6, FilterMethod::kTobit);
  BankState state = bank.InitialState();
  for (int k = 0; k < 80; ++k) ASSERT_THAT(bank.Step(take.recording.frames[k], state), IsOk());
  const BankState before = state;
  motion::Positions corrected = FilteredPositions(state);
  corrected.col(2) += Eigen::Vector3d(0.01, -0.02, 0.03);
  corrected(0, 4) = std::numeric_limits<double>::quiet_NaN();  // skipped: not finite
  ASSERT_THAT(bank.SetPositions(corrected, state), IsOk());
  EXPECT_TRUE(MatricesNear(state.joints[2].position_m(), corrected.col(2), 0.0));
  EXPECT_TRUE(MatricesNear(state.joints[4].position_m(), before.joints[4].position_m(), 0.0));
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(MatricesNear(state.joints[2].axes[i].P, before.joints[2].axes[i].P, 0.0));
    EXPECT_EQ(state.joints[2].axes[i].x[1], before.joints[2].axes[i].x[1]);
  }
  // The next band centres on the corrected position.
  ASSERT_THAT(bank.Step(take.recording.frames[80], state), IsOk());
  const Eigen::Vector3d centre =
      0.5 * (state.joints[2].band_lower_m + state.joints[2].band_upper_m);
  EXPECT_TRUE(MatricesNear(centre, corrected.col(2), 1e-12));
  EXPECT_THAT(bank.SetPositions(motion::Positions::Zero(3, 5), state),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("5 joints")));
}

TEST(FilterBank, RejectsMalformedFramesAndForeignStates) {
  const FilterBank bank = MakeBank(6, FilterMethod::kTobit);
  BankState state = bank.InitialState();
  EXPECT_THAT(bank.Step(motion::Frame::Zero(5, 0), state),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("5 joints")));
  motion::Frame bad_confidence = motion::Frame::Zero(6, 0);
  bad_confidence.confidence = Eigen::VectorXd::Ones(4);
  EXPECT_THAT(bank.Step(bad_confidence, state),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("confidences")));
  EXPECT_EQ(state.frame_count, 0);
  EXPECT_FALSE(state.joints[0].initialized);
  // An empty confidence vector means every joint is present.
  motion::Frame no_confidence = motion::Frame::Zero(6, 0);
  no_confidence.confidence.resize(0);
  EXPECT_THAT(bank.Step(no_confidence, state), IsOk());
  EXPECT_TRUE(state.joints[5].initialized);
  BankState foreign = MakeBank(4, FilterMethod::kTobit).InitialState();
  EXPECT_THAT(bank.Step(motion::Frame::Zero(6, 0), foreign),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("does not match")));
}

TEST(FilterBankOptions, ValidateNamesTheBadField) {
  FilterBank::Options options;
  EXPECT_THAT(options.Validate(), IsOk());
  options.velocity_window_frames = 0;
  EXPECT_THAT(FilterBank::Create(6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("velocity_window_frames")));
  options = {};
  options.band_margin_sigmas = -1.0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("band_margin_sigmas")));
  options = {};
  options.reinitialise_after_coasting_frames = 0;
  EXPECT_THAT(options.Validate(), StatusIs(absl::StatusCode::kInvalidArgument,
                                           HasSubstr("reinitialise_after_coasting_frames")));
  options = {};
  options.missing_confidence_threshold = 1.0;
  EXPECT_THAT(options.Validate(), StatusIs(absl::StatusCode::kInvalidArgument,
                                           HasSubstr("missing_confidence_threshold")));
  options = {};
  options.model.process_noise = -1.0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("process_noise")));
  options = {};
  options.unscented.alpha = 2.0;
  EXPECT_THAT(options.Validate(), StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("alpha")));
  EXPECT_THAT(FilterBank::Create(0, FilterBank::Options{}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("joint_count")));
}

}  // namespace
}  // namespace mocap::filters
