#include "core/filters/fixed_lag_smoother.h"

#include <cmath>
#include <vector>

#include "core/filters/rts_smoother.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/filters/filter_test_util.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::filters {
namespace {

using ::mocap::filters::testing::MakeSineTake;
using ::mocap::filters::testing::SineTakeOptions;
using ::mocap::filters::testing::SyntheticTake;
using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

// Per joint axis, the bank's history as AxisFilterSteps.
using History = std::vector<std::vector<AxisFilterStep>>;  // [j·3 + i][k]

void Append(const BankState& state, History& history) {
  history.resize(state.joints.size() * 3);
  for (size_t j = 0; j < state.joints.size(); ++j) {
    for (int i = 0; i < 3; ++i) {
      AxisFilterStep step;
      step.filtered = state.joints[j].axes[i];
      step.transition = state.last_transition;
      step.process_noise = state.last_process_noise;
      step.restart = state.joints[j].restarted;
      history[j * 3 + i].push_back(step);
    }
  }
}

TEST(FixedLagSmoother, EqualsTheFullRtsOverEveryPrefix) {
  // x_{k−L|k} from the window equals entry k−L of the full RTS over frames 0..k
  // (algorithms.md §4.3), here with drops, jitter, spikes and a joint that
  // appears late and is lost for a while.
  SineTakeOptions take_options;
  take_options.seed = 101;
  take_options.frame_count = 160;
  take_options.drop_probability = 0.1;
  take_options.jitter_us = 2000.0;
  take_options.spike_probability = 0.03;
  SyntheticTake take = MakeSineTake(take_options);
  for (int k = 0; k < 15; ++k) take.recording.frames[k].confidence[4] = 0.0;
  for (int k = 60; k < 70; ++k) take.recording.frames[k].confidence[1] = 0.0;
  for (const FilterMethod method : {FilterMethod::kKalman, FilterMethod::kTobit}) {
    for (const int lag : {0, 1, 7, 25}) {
      FilterBank::Options options;
      options.method = method;
      options.velocity_window_frames = 20;
      const FilterBank bank = *FilterBank::Create(6, options);
      FixedLagSmoother::Options lag_options;
      lag_options.lag_frames = lag;
      const FixedLagSmoother smoother = *FixedLagSmoother::Create(6, lag_options);
      BankState state = bank.InitialState();
      FixedLagState window = smoother.InitialState();
      History history;
      int compared = 0;
      for (int k = 0; k < take.recording.frame_count(); ++k) {
        ASSERT_THAT(bank.Step(take.recording.frames[k], state), IsOk());
        ASSERT_THAT(smoother.Push(state, window), IsOk());
        Append(state, history);
        ASSERT_EQ(window.has_output, k >= lag);
        if (!window.has_output) continue;
        ASSERT_EQ(window.output_frame_index, k - lag);
        ASSERT_EQ(window.output_capture_time_us, take.recording.frames[k - lag].capture_time_us);
        for (int j = 0; j < 6; ++j) {
          // The joint's history starts at its first initialised frame.
          int first = 0;
          while (first <= k && !history[j * 3][first].restart) ++first;
          if (k - lag < first) {
            EXPECT_TRUE(std::isnan(window.position_m(j)[0])) << "joint " << j << " frame " << k;
            continue;
          }
          for (int i = 0; i < 3; ++i) {
            const std::vector<AxisFilterStep> prefix(history[j * 3 + i].begin() + first,
                                                     history[j * 3 + i].begin() + k + 1);
            const AxisState expected = RtsSmoothAxis(prefix)[k - lag - first];
            EXPECT_NEAR(window.position_m(j)[i], expected.x[0], 1e-12)
                << "method " << static_cast<int>(method) << " lag " << lag << " frame " << k;
            EXPECT_NEAR(window.velocity_mps(j)[i], expected.x[1], 1e-10);
            EXPECT_NEAR(window.position_covariance_m2(j)(i, i), expected.P(0, 0), 1e-15);
          }
          ++compared;
        }
      }
      EXPECT_GT(compared, 6 * (take.recording.frame_count() - lag - 20));
    }
  }
}

TEST(FixedLagSmoother, WindowCoveringTheWholeTakeIsTheFullRts) {
  SineTakeOptions take_options;
  take_options.seed = 111;
  take_options.frame_count = 50;
  const SyntheticTake take = MakeSineTake(take_options);
  const FilterBank bank = *FilterBank::Create(6, FilterBank::Options{});
  FixedLagSmoother::Options lag_options;
  lag_options.lag_frames = 60;  // L ≥ N − 1
  const FixedLagSmoother smoother = *FixedLagSmoother::Create(6, lag_options);
  BankState state = bank.InitialState();
  FixedLagState window = smoother.InitialState();
  for (const motion::Frame& frame : take.recording.frames) {
    ASSERT_THAT(bank.Step(frame, state), IsOk());
    ASSERT_THAT(smoother.Push(state, window), IsOk());
  }
  EXPECT_FALSE(window.has_output);
  const std::vector<motion::Positions> flushed = smoother.SmoothWindow(window);
  absl::StatusOr<motion::Recording> full = RtsSmoothRecording(bank, take.recording);
  ASSERT_THAT(full, IsOk());
  ASSERT_EQ(flushed.size(), full->frames.size());
  for (size_t k = 0; k < flushed.size(); ++k) {
    EXPECT_TRUE(MatricesNear(flushed[k], full->frames[k].positions_m, 1e-12)) << "frame " << k;
  }
}

TEST(FixedLagSmoother, RejectsMismatchedStatesAndBadOptions) {
  const FixedLagSmoother smoother = *FixedLagSmoother::Create(6, FixedLagSmoother::Options{});
  FixedLagState window = smoother.InitialState();
  const BankState other = FilterBank::Create(4, FilterBank::Options{})->InitialState();
  EXPECT_THAT(smoother.Push(other, window),
              StatusIs(absl::StatusCode::kFailedPrecondition, HasSubstr("does not match")));
  FixedLagSmoother::Options options;
  options.lag_frames = -1;
  EXPECT_THAT(FixedLagSmoother::Create(6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("lag_frames")));
}

}  // namespace
}  // namespace mocap::filters
