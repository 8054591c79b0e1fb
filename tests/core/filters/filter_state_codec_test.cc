// Encode / Decode of BankState, FixedLagState and OneEuroFilter::State: each
// round-trips a state that real frames made (drops, spikes, lost joints, a
// full velocity window and lag window), refuses every truncation, and
// refuses what InitialState could not have made (another shape, an index
// out of its range).
#include "core/filters/filter_state_codec.h"

#include <cstdint>
#include <string>
#include <utility>

#include "core/base/byte_codec.h"
#include "gtest/gtest.h"
#include "tests/core/filters/filter_test_util.h"
#include "tests/testing/codec_round_trip.h"

namespace mocap::filters {
namespace {

using ::mocap::filters::testing::MakeSineTake;
using ::mocap::filters::testing::SineTakeOptions;
using ::mocap::filters::testing::SyntheticTake;
using ::mocap::testing::CodecRoundTrips;

constexpr int kWindow = 8;  // N, the velocity window (frames)
constexpr int kLag = 5;     // L, the fixed lag (frames)

FilterBank MakeBank() {
  FilterBank::Options options;
  options.method = FilterMethod::kTobit;
  options.velocity_window_frames = kWindow;
  return *FilterBank::Create(6, options);
}

FixedLagSmoother MakeSmoother() {
  FixedLagSmoother::Options options;
  options.lag_frames = kLag;
  return *FixedLagSmoother::Create(6, options);
}

// The bank and lag states after `frames` frames of a noisy sine take with a
// joint lost from frame 5 to 14 (so it coasts and has counters).
std::pair<BankState, FixedLagState> RunStates(int frames) {
  SineTakeOptions take_options;
  take_options.seed = 17;
  take_options.frame_count = frames;
  take_options.spike_probability = 0.05;
  take_options.jitter_us = 1500.0;
  SyntheticTake take = MakeSineTake(take_options);
  for (int k = 5; k < 15 && k < frames; ++k) take.recording.frames[k].confidence[2] = 0.0;
  const FilterBank bank = MakeBank();
  const FixedLagSmoother smoother = MakeSmoother();
  BankState state = bank.InitialState();
  FixedLagState lag = smoother.InitialState();
  for (const motion::Frame& frame : take.recording.frames) {
    EXPECT_TRUE(bank.Step(frame, state).ok());
    EXPECT_TRUE(smoother.Push(state, lag).ok());
  }
  return {state, lag};
}

template <typename T>
std::string Bytes(const T& state) {
  base::ByteWriter out;
  Encode(state, out);
  return std::move(out).Release();
}

template <typename T>
bool Decodes(const std::string& bytes, T shape) {
  base::ByteReader in(bytes);
  return Decode(in, shape) && in.empty();
}

TEST(FilterStateCodec, BankStatesRoundTripFreshPartAndFull) {
  const BankState shape = MakeBank().InitialState();
  EXPECT_TRUE(CodecRoundTrips(shape, shape));
  // 3 frames: the velocity window part full; 40: full and wrapped around.
  for (int frames : {3, 40}) {
    const BankState state = RunStates(frames).first;
    EXPECT_EQ(state.frame_count, frames);
    EXPECT_TRUE(CodecRoundTrips(state, shape)) << frames << " frames";
  }
  EXPECT_GT(RunStates(40).first.joints[2].counters.missing, 0);  // the lost joint is in it
}

TEST(FilterStateCodec, FixedLagStatesRoundTripBeforeAndAfterTheFirstOutput) {
  const FixedLagState shape = MakeSmoother().InitialState();
  EXPECT_TRUE(CodecRoundTrips(shape, shape));
  for (int frames : {3, 40}) {
    const FixedLagState lag = RunStates(frames).second;
    EXPECT_EQ(lag.has_output, frames > kLag);
    EXPECT_TRUE(CodecRoundTrips(lag, shape)) << frames << " frames";
  }
}

TEST(FilterStateCodec, OneEuroStatesRoundTrip) {
  const OneEuroFilter filter = *OneEuroFilter::Create({});
  OneEuroFilter::State state;
  EXPECT_TRUE(CodecRoundTrips(state, OneEuroFilter::State{}));
  for (int i = 0; i < 5; ++i) filter.Filter(0.1 * i, 33333 * i, state);
  EXPECT_TRUE(state.initialized);
  EXPECT_TRUE(CodecRoundTrips(state, OneEuroFilter::State{}));
}

TEST(FilterStateCodec, LearnedNoiseEstimatesRoundTripAndRefuseBadCounts) {
  // Fresh, after a few measurements (the run not yet four long) and after samples.
  NoiseEstimate estimate = InitialNoiseEstimate(Eigen::Vector3d(1e-4, 2e-4, 3e-4));
  EXPECT_TRUE(CodecRoundTrips(estimate, NoiseEstimate{}));
  AdaptiveNoiseOptions options;
  options.measurement = true;
  for (int k = 0; k < 2; ++k) {
    ObserveNoise(options, Eigen::Vector3d(0.01 * k, 1.0, -2.0), 1.0 / 30, true, estimate);
  }
  EXPECT_TRUE(CodecRoundTrips(estimate, NoiseEstimate{}));
  for (int k = 2; k < 9; ++k) {
    ObserveNoise(options, Eigen::Vector3d(0.01 * k * k, 1.0, -2.0), 1.0 / 30, true, estimate);
  }
  ASSERT_GT(estimate.samples, 0);
  EXPECT_TRUE(CodecRoundTrips(estimate, NoiseEstimate{}));
  // recent_count beyond the three measurements it can hold, samples < 0: refused.
  for (auto change :
       {+[](NoiseEstimate& e) { e.recent_count = 4; }, +[](NoiseEstimate& e) { e.samples = -1; }}) {
    NoiseEstimate bad = estimate;
    change(bad);
    base::ByteWriter out;
    Encode(bad, out);
    base::ByteReader in(out.bytes());
    NoiseEstimate back;
    EXPECT_FALSE(Decode(in, back));
  }
}

TEST(FilterStateCodec, ABankStateOfAnotherShapeIsRefused) {
  const std::string bytes = Bytes(RunStates(10).first);
  EXPECT_TRUE(Decodes(bytes, MakeBank().InitialState()));
  FilterBank::Options wider;
  wider.velocity_window_frames = kWindow + 1;
  EXPECT_FALSE(Decodes(bytes, FilterBank::Create(6, wider)->InitialState()));
  EXPECT_FALSE(Decodes(bytes, FilterBank::Create(5, {})->InitialState()));
}

TEST(FilterStateCodec, BankIndicesOutOfRangeAreRefused) {
  const BankState good = RunStates(10).first;
  const BankState shape = MakeBank().InitialState();
  auto refused = [&](auto change) {
    BankState state = good;
    change(state);
    return !Decodes(Bytes(state), shape);
  };
  // The ring of N = 8 slots: next slot in [0, 7], fill count in [0, 8].
  EXPECT_TRUE(refused([](BankState& s) { s.joints[1].velocity_window_next = kWindow; }));
  EXPECT_TRUE(refused([](BankState& s) { s.joints[1].velocity_window_next = -1; }));
  EXPECT_TRUE(refused([](BankState& s) { s.joints[3].velocity_window_count = kWindow + 1; }));
  EXPECT_TRUE(refused([](BankState& s) { s.joints[0].consecutive_coasting_frames = -1; }));
  EXPECT_TRUE(refused([](BankState& s) { s.frame_count = -1; }));
  // The edges themselves are accepted.
  EXPECT_FALSE(refused([](BankState& s) { s.joints[1].velocity_window_next = kWindow - 1; }));
  EXPECT_FALSE(refused([](BankState& s) { s.joints[3].velocity_window_count = kWindow; }));
}

TEST(FilterStateCodec, ABoolByteOtherThanZeroOrOneIsRefused) {
  std::string bytes = Bytes(RunStates(10).first);
  // After the u32 joint count: joint 0's `initialized`.
  ASSERT_EQ(bytes[4], 1);
  bytes[4] = 2;
  EXPECT_FALSE(Decodes(bytes, MakeBank().InitialState()));
}

TEST(FilterStateCodec, LagCountsThatDisagreeAreRefused) {
  const FixedLagState good = RunStates(10).second;
  const FixedLagState shape = MakeSmoother().InitialState();
  auto refused = [&](auto change) {
    FixedLagState state = good;
    change(state);
    return !Decodes(Bytes(state), shape);
  };
  EXPECT_FALSE(refused([](FixedLagState&) {}));
  // L + 1 = 6 slots: count in [0, 6], newest in [-1, 5].
  EXPECT_TRUE(refused([](FixedLagState& s) { s.count = kLag + 2; }));
  EXPECT_TRUE(refused([](FixedLagState& s) { s.newest = kLag + 1; }));
  EXPECT_TRUE(refused([](FixedLagState& s) { s.newest = -1; }));  // frames held, none newest
  EXPECT_TRUE(refused([](FixedLagState& s) { s.frames_pushed = s.count - 1; }));
  EXPECT_TRUE(refused([](FixedLagState& s) { s.output_frame_index = -1; }));
  FixedLagSmoother::Options longer;
  longer.lag_frames = kLag + 1;
  EXPECT_FALSE(Decodes(Bytes(good), FixedLagSmoother::Create(6, longer)->InitialState()));
}

}  // namespace
}  // namespace mocap::filters
