#include "core/pipeline/refiner.h"

#include <cmath>
#include <string>
#include <vector>

#include "core/io/recording_spec.h"
#include "core/metrics/bone_length_errors.h"
#include "core/metrics/position_errors.h"
#include "core/noise/noise_model.h"
#include "core/pipeline/batch.h"
#include "core/pipeline/joint_placement.h"
#include "core/skeleton/builtin.h"
#include "core/synth/walk.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"
#include "tests/testing/shared_data.h"

namespace mocap::pipeline {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

// A 6 s synthetic walk at 30 Hz and its AWGN-corrupted copy (σ = 7 cm).
struct Take {
  motion::Recording clean;
  motion::Recording noisy;
};

Take MakeTake(const std::string& skeleton, uint64_t seed) {
  synth::WalkOptions walk;
  walk.skeleton = skeleton;
  walk.duration_s = 6.0;
  walk.rate_hz = 30.0;
  walk.seed = seed;
  Take take;
  take.clean = *synth::Walk(walk);
  noise::NoiseOptions noise;
  noise.model = noise::NoiseModel::kAwgn;
  take.noisy = *noise::Corrupt(take.clean, noise, seed);
  return take;
}

Options OptionsFor(const std::string& name, const motion::Recording& recording) {
  Options options = DefaultOptions(*ParseMethodName(name));
  options.nominal_rate_hz = recording.nominal_rate_hz;
  return options;
}

double Rmse(const std::vector<RefinedFrame>& refined, const motion::Recording& truth) {
  return metrics::ComparePositions(ToRecording(refined, truth), truth)->per_coordinate_rmse_m;
}

double BoneRmse(const std::vector<RefinedFrame>& refined, const motion::Recording& truth) {
  return metrics::CompareBoneLengths(ToRecording(refined, truth), truth)->rmse_m;
}

TEST(MethodNames, RoundTripEveryName) {
  for (const std::string& name : MethodNames()) {
    absl::StatusOr<MethodChoice> choice = ParseMethodName(name);
    ASSERT_THAT(choice, IsOk()) << name;
    EXPECT_EQ(MethodName(*choice), name);
  }
  EXPECT_THAT(ParseMethodName("tkf+magic"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("tkf_g-de_ref")));
}

TEST(Refiner, TheProcessNoiseRateScalesQByTheSessionsRate) {
  // At 120 Hz, default's q (tuned at 30 Hz) with process_noise_rate_hz 30
  // runs the filter of q · 120/30 given as is: the same outputs, bit for bit.
  synth::WalkOptions walk;
  walk.duration_s = 2.0;
  walk.rate_hz = 120.0;
  noise::NoiseOptions noise;
  noise.model = noise::NoiseModel::kAwgn;
  const motion::Recording noisy = *noise::Corrupt(*synth::Walk(walk), noise, 3);
  Options scaled = OptionsFor("default", noisy);
  ASSERT_EQ(scaled.process_noise_rate_hz, 30.0);
  Options given = scaled;
  given.process_noise_rate_hz = 0.0;
  given.filter.model.process_noise = scaled.filter.model.process_noise * 4.0;
  Options unscaled = scaled;
  unscaled.process_noise_rate_hz = 0.0;
  const std::vector<RefinedFrame> a = *RefineRecording(noisy, scaled);
  const std::vector<RefinedFrame> b = *RefineRecording(noisy, given);
  const std::vector<RefinedFrame> c = *RefineRecording(noisy, unscaled);
  ASSERT_EQ(a.size(), b.size());
  bool differs_from_unscaled = false;
  for (size_t k = 0; k < a.size(); ++k) {
    ASSERT_TRUE((a[k].positions_m.array() == b[k].positions_m.array()).all()) << "frame " << k;
    differs_from_unscaled |= !(a[k].positions_m.array() == c[k].positions_m.array()).all();
  }
  EXPECT_TRUE(differs_from_unscaled);
  // At the tuning rate the factor is exactly 1: the same outputs as without it.
  const Take take = MakeTake("cmu21", 4);
  Options at_30 = OptionsFor("default", take.noisy);
  Options off = at_30;
  off.process_noise_rate_hz = 0.0;
  const std::vector<RefinedFrame> d = *RefineRecording(take.noisy, at_30);
  const std::vector<RefinedFrame> e = *RefineRecording(take.noisy, off);
  for (size_t k = 0; k < d.size(); ++k) {
    ASSERT_TRUE((d[k].positions_m.array() == e[k].positions_m.array()).all()) << "frame " << k;
  }
  Options bad = at_30;
  bad.process_noise_rate_hz = -1.0;
  EXPECT_THAT(Refiner::Create(take.noisy.skeleton, bad).status(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("process_noise_rate_hz")));
}

TEST(Refiner, RawPassesTheInputThroughAndHoldsMissingJoints) {
  Take take = MakeTake("lower6", 3);
  absl::StatusOr<Refiner> refiner =
      Refiner::Create(take.noisy.skeleton, OptionsFor("raw", take.noisy));
  ASSERT_THAT(refiner, IsOk());
  std::vector<RefinedFrame> out;
  ASSERT_THAT(refiner->Push(7, take.noisy.frames[0], out), IsOk());
  motion::Frame second = take.noisy.frames[1];
  second.confidence[2] = 0.0;  // LeftAnkle lost
  ASSERT_THAT(refiner->Push(8, second, out), IsOk());
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].sequence, 7u);
  EXPECT_TRUE(MatricesNear(out[0].positions_m, take.noisy.frames[0].positions_m, 0.0));
  EXPECT_EQ(out[1].report.missing_joints, 1);
  EXPECT_TRUE(
      MatricesNear(out[1].positions_m.col(2), take.noisy.frames[0].positions_m.col(2), 0.0));
  EXPECT_TRUE(MatricesNear(out[1].positions_m.col(1), second.positions_m.col(1), 0.0));
}

TEST(Refiner, RejectsAFrameOfTheWrongSizeAndCarriesOn) {
  Take take = MakeTake("lower6", 4);
  absl::StatusOr<Refiner> refiner =
      Refiner::Create(take.noisy.skeleton, OptionsFor("default", take.noisy));
  ASSERT_THAT(refiner, IsOk());
  std::vector<RefinedFrame> out;
  motion::Frame wrong = motion::Frame::Zero(5, 0);
  EXPECT_THAT(refiner->Push(1, wrong, out), StatusIs(absl::StatusCode::kInvalidArgument,
                                                     HasSubstr("frame 1 has 15 coordinates")));
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(refiner->frames_pushed(), 0);
  ASSERT_THAT(refiner->Push(2, take.noisy.frames[0], out), IsOk());
  EXPECT_EQ(out.size(), 1u);
}

TEST(Refiner, NonFiniteAndAbsurdCoordinatesAreMissingNotFatal) {
  Take take = MakeTake("lower6", 5);
  absl::StatusOr<Refiner> refiner =
      Refiner::Create(take.noisy.skeleton, OptionsFor("tkf", take.noisy));
  ASSERT_THAT(refiner, IsOk());
  std::vector<RefinedFrame> out;
  for (int k = 0; k < 10; ++k) ASSERT_THAT(refiner->Push(k, take.noisy.frames[k], out), IsOk());
  motion::Frame bad = take.noisy.frames[10];
  bad.positions_m(0, 1) = std::nan("");
  bad.positions_m(2, 4) = 1e9;
  ASSERT_THAT(refiner->Push(10, bad, out), IsOk());
  EXPECT_EQ(out.back().report.missing_joints, 2);
  EXPECT_TRUE(out.back().positions_m.allFinite());
}

// A joint the input never measures (as the hand tips of a Kinect export)
// comes out finite, flagged unobserved, with the placed joint's σ; the other
// joints keep their bone constraint.
TEST(Refiner, AJointNeverObservedIsPlacedFromTheSkeletonAndFlagged) {
  Take take = MakeTake("cmu21", 6);
  const int hand_tip = take.noisy.skeleton.FindJoint("LeftHandIndex1");
  for (motion::Frame& frame : take.noisy.frames) frame.confidence[hand_tip] = 0.0;
  for (const char* method : {"raw", "kf", "tkf", "default", "tkf_g-de_tkf", "one_euro"}) {
    Options options = OptionsFor(method, take.noisy);
    if (std::string(method) == "default") options.lag_ms = 100;
    absl::StatusOr<std::vector<RefinedFrame>> out = RefineRecording(take.noisy, options);
    ASSERT_THAT(out, IsOk()) << method;
    ASSERT_EQ(out->size(), take.noisy.frames.size());
    for (const RefinedFrame& frame : *out) {
      ASSERT_TRUE(frame.positions_m.allFinite()) << method << " frame " << frame.sequence;
      ASSERT_TRUE(frame.position_sigma_m.allFinite()) << method;
      ASSERT_EQ(frame.joint_observed.size(), 21u);
      EXPECT_FALSE(frame.joint_observed[hand_tip]) << method;
      EXPECT_TRUE(frame.joint_observed[0]) << method;
      EXPECT_EQ(frame.position_sigma_m[hand_tip], kPlacedJointSigmaM) << method;
    }
  }
  // The projection still runs on the bones it can constrain: `default`'s
  // other bones keep their lengths (SD over time far below the raw input's).
  absl::StatusOr<std::vector<RefinedFrame>> raw =
      RefineRecording(take.noisy, OptionsFor("raw", take.noisy));
  absl::StatusOr<std::vector<RefinedFrame>> refined =
      RefineRecording(take.noisy, OptionsFor("default", take.noisy));
  ASSERT_THAT(refined, IsOk());
  const int forearm = take.noisy.skeleton.FindJoint("LeftHand") - 1;  // bone ending at LeftHand
  auto sd = [&](const std::vector<RefinedFrame>& frames) {
    double sum = 0, squared = 0;
    for (size_t k = 30; k < frames.size(); ++k) {
      sum += frames[k].bone_lengths_m[forearm];
      squared += frames[k].bone_lengths_m[forearm] * frames[k].bone_lengths_m[forearm];
    }
    const double n = frames.size() - 30;
    return std::sqrt(squared / n - (sum / n) * (sum / n));
  };
  EXPECT_LT(sd(*refined), 0.2 * sd(*raw));
}

TEST(Refiner, AJointMissingOnTheFirstFramesIsNeverNaN) {
  // A sensor that starts without a joint (confidence 0 on frame 0): finite
  // from the first frame, measured once it is seen.
  Take take = MakeTake("lower6", 7);
  for (int k = 0; k < 5; ++k) take.noisy.frames[k].confidence[4] = 0.0;
  for (const char* method : {"kf", "tkf", "default", "offline"}) {
    absl::StatusOr<std::vector<RefinedFrame>> out =
        std::string(method) == "offline"
            ? RefineOffline(take.noisy, DefaultOfflineOptions(OfflineMethod::kOffline))
            : RefineRecording(take.noisy, OptionsFor(method, take.noisy));
    ASSERT_THAT(out, IsOk()) << method;
    for (const RefinedFrame& frame : *out) {
      ASSERT_TRUE(frame.positions_m.allFinite()) << method << " frame " << frame.sequence;
    }
    EXPECT_FALSE((*out)[0].joint_observed[4]) << method;
    EXPECT_TRUE((*out)[5].joint_observed[4]) << method;
  }
}

TEST(Refiner, AFrameWithNoObservedJointIsPredictedAndFlagged) {
  Take take = MakeTake("lower6", 8);
  take.noisy.frames[20].confidence.setZero();
  absl::StatusOr<std::vector<RefinedFrame>> out =
      RefineRecording(take.noisy, OptionsFor("default", take.noisy));
  ASSERT_THAT(out, IsOk());
  const RefinedFrame& blind = (*out)[20];
  EXPECT_TRUE(blind.positions_m.allFinite());
  EXPECT_EQ(blind.report.missing_joints, 6);
  for (bool observed : blind.joint_observed) EXPECT_FALSE(observed);
}

TEST(Refiner, SameSeedGivesBitIdenticalResults) {
  Take take = MakeTake("cmu21", 6);
  Options options = OptionsFor("tkf_g-de_tkf", take.noisy);
  options.evolution.max_generations = 20;
  options.seed = 99;
  absl::StatusOr<std::vector<RefinedFrame>> a = RefineRecording(take.noisy, options);
  absl::StatusOr<std::vector<RefinedFrame>> b = RefineRecording(take.noisy, options);
  ASSERT_THAT(a, IsOk());
  ASSERT_THAT(b, IsOk());
  ASSERT_EQ(a->size(), b->size());
  for (size_t k = 0; k < a->size(); ++k) {
    ASSERT_TRUE(MatricesNear((*a)[k].positions_m, (*b)[k].positions_m, 0.0)) << "frame " << k;
  }
  options.seed = 100;
  absl::StatusOr<std::vector<RefinedFrame>> c = RefineRecording(take.noisy, options);
  ASSERT_THAT(c, IsOk());
  EXPECT_FALSE(MatricesNear(a->back().positions_m, c->back().positions_m, 0.0))
      << "a different seed should draw a different DE population";
}

TEST(Refiner, ACopyMidStreamContinuesExactlyLikeTheOriginal) {
  // What a checkpoint relies on: the whole session state is the value.
  Take take = MakeTake("cmu21", 7);
  for (const char* name : {"tkf_u-de_tkf", "default", "one_euro"}) {
    Options options = OptionsFor(name, take.noisy);
    options.evolution.max_generations = 10;
    absl::StatusOr<Refiner> original = Refiner::Create(take.noisy.skeleton, options);
    ASSERT_THAT(original, IsOk());
    std::vector<RefinedFrame> first, second;
    for (int k = 0; k < 60; ++k)
      ASSERT_THAT(original->Push(k, take.noisy.frames[k], first), IsOk());
    Refiner copy = *original;
    first.clear();
    for (int k = 60; k < 90; ++k) {
      ASSERT_THAT(original->Push(k, take.noisy.frames[k], first), IsOk());
      ASSERT_THAT(copy.Push(k, take.noisy.frames[k], second), IsOk());
    }
    ASSERT_EQ(first.size(), second.size());
    for (size_t i = 0; i < first.size(); ++i) {
      ASSERT_TRUE(MatricesNear(first[i].positions_m, second[i].positions_m, 0.0))
          << name << " " << i;
    }
  }
}

TEST(Refiner, LagEmitsEveryFrameOnceInOrderAndSmooths) {
  Take take = MakeTake("cmu21", 8);
  Options causal = OptionsFor("kf", take.noisy);
  Options lagged = causal;
  lagged.lag_ms = 200;  // 6 frames at 30 Hz
  absl::StatusOr<Refiner> refiner = Refiner::Create(take.noisy.skeleton, lagged);
  ASSERT_THAT(refiner, IsOk());
  EXPECT_EQ(refiner->lag_frames(), 6);
  std::vector<RefinedFrame> out;
  for (int k = 0; k < take.noisy.frame_count(); ++k) {
    ASSERT_THAT(refiner->Push(1000 + k, take.noisy.frames[k], out), IsOk());
    EXPECT_EQ(static_cast<int>(out.size()), std::max(0, k + 1 - 6));
  }
  refiner->Flush(out);
  ASSERT_EQ(static_cast<int>(out.size()), take.noisy.frame_count());
  for (int k = 0; k < take.noisy.frame_count(); ++k) {
    EXPECT_EQ(out[k].sequence, static_cast<uint64_t>(1000 + k));
    EXPECT_EQ(out[k].capture_time_us, take.noisy.frames[k].capture_time_us);
  }
  const double causal_rmse = Rmse(*RefineRecording(take.noisy, causal), take.clean);
  EXPECT_LT(Rmse(out, take.clean), causal_rmse);
}

TEST(Refiner, PushIntoOneRefinedFrameGivesWhatTheAppendingPushGives) {
  // The overload the server streams with: the same bits as the vector Push
  // (an independent Refiner run beside it), every field overwritten although
  // one RefinedFrame is reused, and false while a lag window fills.
  Take take = MakeTake("cmu21", 12);
  for (const int lag_ms : {0, 200}) {
    Options options = OptionsFor(lag_ms > 0 ? "kf" : "default", take.noisy);
    options.lag_ms = lag_ms;
    absl::StatusOr<Refiner> appending = Refiner::Create(take.noisy.skeleton, options);
    absl::StatusOr<Refiner> refilling = Refiner::Create(take.noisy.skeleton, options);
    ASSERT_THAT(appending, IsOk());
    ASSERT_THAT(refilling, IsOk());
    std::vector<RefinedFrame> out;
    RefinedFrame reused;
    for (int k = 0; k < take.noisy.frame_count(); ++k) {
      const size_t before = out.size();
      ASSERT_THAT(appending->Push(500 + k, take.noisy.frames[k], out), IsOk());
      const absl::StatusOr<bool> ready = refilling->Push(500 + k, take.noisy.frames[k], reused);
      ASSERT_THAT(ready, IsOk());
      ASSERT_EQ(*ready, out.size() > before) << "lag " << lag_ms << " frame " << k;
      if (!*ready) continue;
      const RefinedFrame& expected = out.back();
      EXPECT_EQ(reused.sequence, expected.sequence);
      EXPECT_EQ(reused.capture_time_us, expected.capture_time_us);
      EXPECT_EQ(reused.report.missing_joints, expected.report.missing_joints);
      EXPECT_EQ(reused.report.optimiser_generations, expected.report.optimiser_generations);
      EXPECT_EQ(reused.report.bone_error_m, expected.report.bone_error_m);
      ASSERT_TRUE(MatricesNear(reused.positions_m, expected.positions_m, 0.0)) << k;
      ASSERT_TRUE(MatricesNear(reused.position_sigma_m, expected.position_sigma_m, 0.0)) << k;
      ASSERT_TRUE(MatricesNear(reused.bone_lengths_m, expected.bone_lengths_m, 0.0)) << k;
      // Angles may be NaN (undefined) in both: compare them as bits.
      ASSERT_EQ(reused.angles_deg.size(), expected.angles_deg.size());
      for (Eigen::Index i = 0; i < expected.angles_deg.size(); ++i) {
        const double a = reused.angles_deg[i], b = expected.angles_deg[i];
        ASSERT_TRUE(a == b || (std::isnan(a) && std::isnan(b))) << k << " angle " << i;
      }
    }
    EXPECT_EQ(static_cast<int>(out.size()),
              take.noisy.frame_count() - (lag_ms > 0 ? refilling->lag_frames() : 0));
    // The wrong joint count: INVALID_ARGUMENT, the result left as it was.
    const motion::Frame wrong = motion::Frame::Zero(5, 0);
    const RefinedFrame kept = reused;
    EXPECT_THAT(refilling->Push(9999, wrong, reused).status(),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("9999")));
    EXPECT_EQ(reused.sequence, kept.sequence);
  }
}

TEST(Refiner, GivenBoneLengthsAreRestoredByTheProjection) {
  // kf+projection runs the exact projection on every frame.
  Take take = MakeTake("cmu21", 9);
  Options options = OptionsFor("kf+projection_ref", take.noisy);
  const Eigen::VectorXd truth =
      motion::BoneLengths(take.clean.skeleton, take.clean.frames[0].positions_m);
  options.reference_bone_lengths_m.assign(truth.data(), truth.data() + truth.size());
  absl::StatusOr<std::vector<RefinedFrame>> out = RefineRecording(take.noisy, options);
  ASSERT_THAT(out, IsOk());
  for (const RefinedFrame& frame : *out) {
    ASSERT_TRUE(MatricesNear(frame.bone_lengths_m, truth, 1e-6));
  }
}

TEST(Refiner, DefaultProjectsFromTheFirstFrame) {
  // The whole-skeleton prior (bone_length_estimator.h, E4) gives `default`
  // lengths from frame 1 on, so frame 1 is projected onto them already (the
  // fast path accepts up to 5 cm of violation; bone_error_m is the mean
  // |L_m − L̄_m| of the output against those lengths).
  Take take = MakeTake("cmu21", 21);
  const Options options = OptionsFor("default", take.noisy);
  ASSERT_GT(options.bone_estimator.prior_weight, 0.0);
  absl::StatusOr<Refiner> refiner = Refiner::Create(take.noisy.skeleton, options);
  ASSERT_THAT(refiner, IsOk());
  std::vector<RefinedFrame> out;
  ASSERT_THAT(refiner->Push(0, take.noisy.frames[0], out), IsOk());
  ASSERT_EQ(out.size(), 1u);
  EXPECT_GT(out[0].report.optimiser_generations, 0);  // the projection ran on frame 1
  EXPECT_LT(out[0].report.bone_error_m, 0.05);
  // Without the prior nothing is known on frame 1: no projection.
  Options without_prior = options;
  without_prior.bone_estimator.prior_weight = 0.0;
  without_prior.bone_estimator.symmetry_weight = 0.0;
  refiner = Refiner::Create(take.noisy.skeleton, without_prior);
  ASSERT_THAT(refiner, IsOk());
  out.clear();
  ASSERT_THAT(refiner->Push(0, take.noisy.frames[0], out), IsOk());
  EXPECT_EQ(out[0].report.optimiser_generations, 0);
}

TEST(Refiner, ThePriorLowersTheBoneErrorOfARealSubjectNotInItsTable) {
  // CMU subject 09 (09_06, a run) is not one of the subjects the table of
  // proportions comes from (02, 07, 16). At 30 Hz with AWGN σ = 7 cm, `default`
  // with the prior has a lower bone-length RMSE than without it, and below the
  // 1.5 cm of issue 4 (docs/benchmarks.md measures 1.0 cm on this clip).
  MOCAP_REQUIRE_SHARED_DATA(asf, "cmu/asfamc/09-run.asf");
  MOCAP_REQUIRE_SHARED_DATA(amc, "cmu/asfamc/09_06-run.amc");
  absl::StatusOr<motion::Recording> native = io::LoadRecording(asf + "+" + amc);
  ASSERT_THAT(native, IsOk());
  const int factor = static_cast<int>(std::lround(native->nominal_rate_hz / 30.0));
  const motion::Recording clean = motion::Decimate(*native, factor);
  noise::NoiseOptions noise;
  noise.model = noise::NoiseModel::kAwgn;
  const motion::Recording noisy = *noise::Corrupt(clean, noise, 5);
  const Options with_prior = OptionsFor("default", noisy);
  Options without_prior = with_prior;
  without_prior.bone_estimator.prior_weight = 0.0;
  without_prior.bone_estimator.symmetry_weight = 0.0;
  absl::StatusOr<std::vector<RefinedFrame>> prior = RefineRecording(noisy, with_prior);
  absl::StatusOr<std::vector<RefinedFrame>> none = RefineRecording(noisy, without_prior);
  ASSERT_THAT(prior, IsOk());
  ASSERT_THAT(none, IsOk());
  EXPECT_LT(BoneRmse(*prior, clean), BoneRmse(*none, clean));
  EXPECT_LT(BoneRmse(*prior, clean), 0.015);
}

// TKF_U-DE is left out: the paper's objective has no data term, so its best
// member lies anywhere in the uniform box around the TKF band (docs/methods.md
// explains why it can be worse than the raw input); it must still reduce the
// bone-length error, which is what its objective measures.
TEST(Refiner, EveryMethodReducesTheErrorOfTheRawInput) {
  Take take = MakeTake("cmu21", 10);
  absl::StatusOr<std::vector<RefinedFrame>> raw_frames =
      RefineRecording(take.noisy, OptionsFor("raw", take.noisy));
  ASSERT_THAT(raw_frames, IsOk());
  const double raw = Rmse(*raw_frames, take.clean);
  // AWGN σ = 7 cm per axis: the raw per-coordinate RMSE is σ (algorithms.md §6).
  EXPECT_NEAR(raw, 0.07, 0.005);
  for (const std::string& name : MethodNames()) {
    if (name == "raw" || name == "one_euro") continue;  // One Euro at its reference defaults lags
    Options options = OptionsFor(name, take.noisy);
    options.evolution.max_generations = 30;
    if (options.bone_lengths == BoneLengthSource::kGiven) {
      const Eigen::VectorXd truth =
          motion::BoneLengths(take.clean.skeleton, take.clean.frames[0].positions_m);
      options.reference_bone_lengths_m.assign(truth.data(), truth.data() + truth.size());
    }
    absl::StatusOr<std::vector<RefinedFrame>> out = RefineRecording(take.noisy, options);
    ASSERT_THAT(out, IsOk()) << name;
    if (options.method == Method::kTobitUniformDe) {
      EXPECT_LT(BoneRmse(*out, take.clean), BoneRmse(*raw_frames, take.clean)) << name;
    } else {
      EXPECT_LT(Rmse(*out, take.clean), raw) << name;
    }
  }
}

// S' (algorithms.md §3.1): with a data term anchored at the filter's χ_j the
// DE result stays nearer the truth than with the paper's S, whose optimum is
// any pose with the right lengths; both keep the given lengths about as well.
TEST(Refiner, TheDataTermOfSPrimeLowersThePositionErrorOfTheDeRows) {
  Take take = MakeTake("cmu21", 12);
  Options paper = OptionsFor("tkf_g-de_ref", take.noisy);
  const Eigen::VectorXd truth =
      motion::BoneLengths(take.clean.skeleton, take.clean.frames[0].positions_m);
  paper.reference_bone_lengths_m.assign(truth.data(), truth.data() + truth.size());
  Options with_data = paper;
  with_data.objective.data_weight_m = 0.01;
  absl::StatusOr<std::vector<RefinedFrame>> s = RefineRecording(take.noisy, paper);
  absl::StatusOr<std::vector<RefinedFrame>> s_prime = RefineRecording(take.noisy, with_data);
  ASSERT_THAT(s, IsOk());
  ASSERT_THAT(s_prime, IsOk());
  EXPECT_LT(Rmse(*s_prime, take.clean), Rmse(*s, take.clean));
  EXPECT_LT(BoneRmse(*s_prime, take.clean), 2.0 * BoneRmse(*s, take.clean));
  with_data.objective.data_weight_m = -1.0;
  EXPECT_THAT(with_data.Validate(take.noisy.skeleton),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("data_weight_m")));
}

TEST(Options, ValidationNamesTheProblem) {
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  Options options = DefaultOptions(*ParseMethodName("tkf_g-de_tkf"));
  options.lag_ms = 100;
  EXPECT_THAT(options.Validate(cmu21),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("does not support lag_ms")));
  options = DefaultOptions(*ParseMethodName("tkf_g-de_ref"));
  options.reference_bone_lengths_m = {0.4, 0.4};
  EXPECT_THAT(options.Validate(cmu21),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("has 20 bones")));
  options.reference_bone_lengths_m.assign(20, 0.3);
  options.reference_bone_lengths_m[3] = -1;
  EXPECT_THAT(options.Validate(cmu21),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("LeftFoot-LeftToeBase")));
  options = DefaultOptions({});
  options.nominal_rate_hz = 0;
  EXPECT_THAT(options.Validate(cmu21),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("nominal_rate_hz")));
}

}  // namespace
}  // namespace mocap::pipeline
