#include "core/pipeline/offline_smoother.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/filters/rts_smoother.h"
#include "core/noise/noise_model.h"
#include "core/pipeline/batch.h"
#include "core/synth/walk.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::pipeline {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A 6 s cmu21 walk at 30 Hz with the dmocap noise (jitter, bias, spikes and
// dropouts) and one joint missing for the first 10 frames (initialised late).
motion::Recording Take(uint64_t seed) {
  synth::WalkOptions walk;
  walk.duration_s = 6.0;
  walk.rate_hz = 30.0;
  walk.seed = seed;
  noise::NoiseOptions noise;
  noise.model = noise::NoiseModel::kDmocap;
  noise.dmocap.dropout_start_probability = 0.02;
  motion::Recording take = *noise::Corrupt(*synth::Walk(walk), noise, seed);
  for (int k = 0; k < 10; ++k) take.frames[k].confidence[5] = 0.0;
  return take;
}

// `offline`'s own forward options (the KF of the defaults), with a velocity
// decay so that predicted frames have their decayed F, Q.
Options OfflineOptionsFor(const motion::Recording& take) {
  Options options = DefaultOfflineStreamingOptions();
  options.nominal_rate_hz = take.nominal_rate_hz;
  options.filter.missing_velocity_decay_s = 0.3;
  return options;
}

// The TKF (filter_method 3) with a narrow band (5-frame |v_max| window, κ = 0)
// and a high p_U floor: axes coast and tracks re-initialise (restarts), which
// the KF never does.
Options RestartingOptionsFor(const motion::Recording& take) {
  Options options = OfflineOptionsFor(take);
  options.default_filter = filters::FilterMethod::kTobit;
  options.filter.velocity_window_frames = 5;
  options.filter.band_margin_sigmas = 0.0;
  options.filter.tobit.min_uncensored_probability = 0.2;
  options.filter.reinitialise_after_coasting_frames = 3;
  return options;
}

// The reference: every frame's filter state recorded from the Refiner itself
// (as `offline` kept it before OfflineSmoother), then RtsSmoothAxis over the
// whole history of each joint axis. Frame-major k·3J + 3j + i; NaN positions
// where the filter had not seen the joint.
struct Smoothed {
  std::vector<double> positions_m, variances_m2;
  int restarts = 0;  // axis-frames where a seen joint restarted
};

Smoothed SmoothWholeHistory(const motion::Recording& take, Options options) {
  options.method = Method::kDefault;
  Refiner refiner = *Refiner::Create(take.skeleton, options);
  const filters::FilterBank bank =
      *filters::FilterBank::Create(take.skeleton.joint_count(), refiner.filter_options());
  const int J = take.skeleton.joint_count();
  const size_t K = take.frames.size();
  std::vector<filters::BankState> states;
  RefinedFrame unused;
  for (size_t k = 0; k < K; ++k) {
    EXPECT_THAT(refiner.Push(k, take.frames[k], unused), IsOk());
    states.push_back(*refiner.filter_state());
  }
  Smoothed out;
  out.positions_m.assign(K * 3 * J, kNaN);
  out.variances_m2.assign(K * 3 * J, kNaN);
  for (int j = 0; j < J; ++j) {
    for (int i = 0; i < 3; ++i) {
      std::vector<filters::AxisFilterStep> history(K);
      for (size_t k = 0; k < K; ++k) {
        const filters::JointState& joint = states[k].joints[j];
        history[k].filtered = joint.axes[i];
        history[k].transition = states[k].last_transition;
        history[k].process_noise = states[k].last_process_noise;
        history[k].restart = joint.restarted || !joint.initialized;
        if (joint.initialized && joint.restarted && k > 0 && states[k - 1].joints[j].initialized) {
          ++out.restarts;
        }
        if (bank.IsMissing(take.frames[k], j)) {
          const double d =
              filters::MissingVelocityDecay(bank.options(), history[k].transition(0, 1));
          const Eigen::Matrix2d D = Eigen::Vector2d(1.0, d).asDiagonal();
          history[k].transition = D * history[k].transition;
          history[k].process_noise = D * history[k].process_noise * D;
        }
      }
      const std::vector<filters::AxisState> smoothed = filters::RtsSmoothAxis(history);
      for (size_t k = 0; k < K; ++k) {
        if (!states[k].joints[j].initialized) continue;
        out.positions_m[k * 3 * J + 3 * j + i] = smoothed[k].x[0];
        out.variances_m2[k * 3 * J + 3 * j + i] = smoothed[k].P(0, 0);
      }
    }
  }
  return out;
}

// What Smooth hands out, in the reference's layout, and the order of the blocks.
struct Visited {
  Smoothed smoothed;
  std::vector<size_t> block_begins;
  std::vector<int> visits;  // per frame
};

Visited SmoothInBlocks(const motion::Recording& take, const Options& options, int block_frames) {
  const int J = take.skeleton.joint_count();
  const size_t K = take.frames.size();
  Visited out;
  out.smoothed.positions_m.assign(K * 3 * J, -1.0);
  out.smoothed.variances_m2.assign(K * 3 * J, -1.0);
  out.visits.assign(K, 0);
  absl::StatusOr<OfflineSmoother> smoother = OfflineSmoother::Create(take, options, block_frames);
  EXPECT_THAT(smoother, IsOk());
  if (!smoother.ok()) return out;
  EXPECT_THAT(smoother->Smooth(take,
                               [&](const SmoothedBlock& block) {
                                 out.block_begins.push_back(block.begin);
                                 for (size_t k = block.begin; k < block.end; ++k) {
                                   ++out.visits[k];
                                   for (int j = 0; j < J; ++j) {
                                     for (int i = 0; i < 3; ++i) {
                                       const size_t at = k * 3 * J + 3 * j + i;
                                       out.smoothed.positions_m[at] = block.position_m(k, j, i);
                                       out.smoothed.variances_m2[at] =
                                           block.is_initialized(k, j) ? block.variance_m2(k, j, i)
                                                                      : kNaN;
                                     }
                                   }
                                 }
                               }),
              IsOk());
  return out;
}

// Bit for bit, NaN where the reference has NaN.
void ExpectSameBits(const std::vector<double>& actual, const std::vector<double>& expected,
                    const char* what, int block_frames) {
  ASSERT_EQ(actual.size(), expected.size());
  for (size_t n = 0; n < expected.size(); ++n) {
    if (std::isnan(expected[n])) {
      ASSERT_TRUE(std::isnan(actual[n])) << what << " " << n << ", blocks of " << block_frames;
    } else {
      ASSERT_EQ(actual[n], expected[n]) << what << " " << n << ", blocks of " << block_frames;
    }
  }
}

TEST(OfflineSmoother, GivesTheBitsOfTheRtsPassOverTheWholeHistoryForAnyBlockSize) {
  const motion::Recording take = Take(21);
  const size_t K = take.frames.size();  // 180
  for (const bool restarting : {false, true}) {
    const Options options = restarting ? RestartingOptionsFor(take) : OfflineOptionsFor(take);
    const Smoothed whole = SmoothWholeHistory(take, options);
    // What the backward pass must carry across a block boundary: a joint
    // seen late, predicted frames and (TKF) restarts.
    if (restarting) {
      ASSERT_GT(whole.restarts, 0);
    }
    for (int block_frames : {1, 7, 64, 179, 180, 1024}) {
      SCOPED_TRACE(::testing::Message() << "restarting " << restarting);
      const Visited blocks = SmoothInBlocks(take, options, block_frames);
      ExpectSameBits(blocks.smoothed.positions_m, whole.positions_m, "position", block_frames);
      ExpectSameBits(blocks.smoothed.variances_m2, whole.variances_m2, "variance", block_frames);
      // Every frame once, newest block first.
      for (size_t k = 0; k < K; ++k) ASSERT_EQ(blocks.visits[k], 1) << k;
      const size_t blocks_expected = (K + block_frames - 1) / block_frames;
      ASSERT_EQ(blocks.block_begins.size(), blocks_expected) << block_frames;
      for (size_t b = 0; b < blocks_expected; ++b) {
        EXPECT_EQ(blocks.block_begins[b], (blocks_expected - 1 - b) * block_frames);
      }
    }
  }
}

TEST(OfflineSmoother, ReRunsTheWholeRefinerWhenTheProjectionFeedsBack) {
  // With feedback the filter state depends on the projection: the checkpoints
  // are Refiners, and the blocks still give the whole-history bits.
  const motion::Recording take = Take(22);
  Options options = RestartingOptionsFor(take);
  options.projection_feedback = true;
  const Smoothed whole = SmoothWholeHistory(take, options);
  const Smoothed without = SmoothWholeHistory(take, RestartingOptionsFor(take));
  EXPECT_NE(whole.positions_m, without.positions_m);  // the feedback changes the pass
  for (int block_frames : {5, 64}) {
    const Visited blocks = SmoothInBlocks(take, options, block_frames);
    ExpectSameBits(blocks.smoothed.positions_m, whole.positions_m, "position", block_frames);
    ExpectSameBits(blocks.smoothed.variances_m2, whole.variances_m2, "variance", block_frames);
  }
}

TEST(OfflineSmoother, FlagsTheMeasuredJointsOfEveryFrame) {
  const motion::Recording take = Take(23);
  absl::StatusOr<OfflineSmoother> smoother =
      OfflineSmoother::Create(take, OfflineOptionsFor(take), 16);
  ASSERT_THAT(smoother, IsOk());
  int checked = 0;
  ASSERT_THAT(smoother->Smooth(take,
                               [&](const SmoothedBlock& block) {
                                 for (size_t k = block.begin; k < block.end; ++k) {
                                   for (int j = 0; j < block.joint_count; ++j) {
                                     EXPECT_EQ(block.is_observed(k, j),
                                               !smoother->bank().IsMissing(take.frames[k], j));
                                     ++checked;
                                   }
                                 }
                                 // Joint 5 (confidence 0 on frames 0–9) is not seen before.
                                 if (block.begin == 0) {
                                   EXPECT_FALSE(block.is_initialized(9, 5));
                                 }
                               }),
              IsOk());
  EXPECT_EQ(checked, static_cast<int>(take.frames.size()) * take.skeleton.joint_count());
}

TEST(OfflineSmoother, RefusesBadBlocksFramesAndAnotherRecording) {
  const motion::Recording take = Take(24);
  EXPECT_THAT(OfflineSmoother::Create(take, OfflineOptionsFor(take), 0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("block_frames")));
  motion::Recording bad = take;
  bad.frames[37].positions_m = motion::Positions::Zero(3, 5);  // 5 joints of cmu21's 21
  EXPECT_THAT(OfflineSmoother::Create(bad, OfflineOptionsFor(take)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 37")));
  Options feedback = OfflineOptionsFor(take);
  feedback.projection_feedback = true;
  EXPECT_THAT(OfflineSmoother::Create(bad, feedback),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 37")));
  absl::StatusOr<OfflineSmoother> smoother = OfflineSmoother::Create(take, OfflineOptionsFor(take));
  ASSERT_THAT(smoother, IsOk());
  motion::Recording shorter = take;
  shorter.frames.pop_back();
  EXPECT_THAT(smoother->Smooth(shorter, [](const SmoothedBlock&) {}),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("179 frames")));
}

}  // namespace
}  // namespace mocap::pipeline
