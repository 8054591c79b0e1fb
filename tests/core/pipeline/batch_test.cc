#include "core/pipeline/batch.h"

#include <cmath>
#include <vector>

#include "core/metrics/position_errors.h"
#include "core/noise/noise_model.h"
#include "core/synth/walk.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::pipeline {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;

TEST(RefineOffline, OfflineBeatsTheCausalDefaultAndKeepsBonesConstant) {
  synth::WalkOptions walk;
  walk.duration_s = 8.0;
  walk.rate_hz = 30.0;
  const motion::Recording clean = *synth::Walk(walk);
  noise::NoiseOptions noise;
  noise.model = noise::NoiseModel::kAwgn;
  const motion::Recording noisy = *noise::Corrupt(clean, noise, 11);
  Options causal = DefaultOptions({});
  causal.nominal_rate_hz = 30.0;
  OfflineOptions offline;
  offline.streaming.nominal_rate_hz = 30.0;
  absl::StatusOr<std::vector<RefinedFrame>> streamed = RefineRecording(noisy, causal);
  absl::StatusOr<std::vector<RefinedFrame>> smoothed = RefineOffline(noisy, offline);
  ASSERT_THAT(streamed, IsOk());
  ASSERT_THAT(smoothed, IsOk());
  ASSERT_EQ(smoothed->size(), noisy.frames.size());
  const double causal_rmse =
      metrics::ComparePositions(ToRecording(*streamed, clean), clean)->per_coordinate_rmse_m;
  const double offline_rmse =
      metrics::ComparePositions(ToRecording(*smoothed, clean), clean)->per_coordinate_rmse_m;
  EXPECT_LT(offline_rmse, causal_rmse);
  // One set of lengths for the whole recording: every frame has the first's,
  // to the projection's tolerance (1e-5 m) on both sides.
  for (const RefinedFrame& frame : *smoothed) {
    ASSERT_TRUE(MatricesNear(frame.bone_lengths_m, smoothed->front().bone_lengths_m, 2e-5));
  }
}

// The lengths offline holds are the forward pass's estimator's after the
// whole recording (debiased, with the prior): closer to the clean skeleton's
// than the median of the raw lengths, which the noise inflates (for a bone
// of length L under σ per axis, E‖·‖² = L² + 6σ²).
TEST(RefineOffline, BoneLengthsComeFromTheWholeRecordingsEstimator) {
  synth::WalkOptions walk;
  walk.duration_s = 6.0;
  walk.rate_hz = 30.0;
  const motion::Recording clean = *synth::Walk(walk);
  noise::NoiseOptions noise;
  noise.model = noise::NoiseModel::kAwgn;
  const motion::Recording noisy = *noise::Corrupt(clean, noise, 3);
  OfflineOptions offline;
  offline.streaming.nominal_rate_hz = 30.0;
  absl::StatusOr<std::vector<RefinedFrame>> smoothed = RefineOffline(noisy, offline);
  ASSERT_THAT(smoothed, IsOk());
  OfflineOptions from_raw = offline;
  from_raw.streaming.bone_lengths = BoneLengthSource::kFromRaw;
  absl::StatusOr<std::vector<RefinedFrame>> raw_medians = RefineOffline(noisy, from_raw);
  ASSERT_THAT(raw_medians, IsOk());
  double estimator_error = 0.0, median_error = 0.0;
  for (int m = 0; m < clean.skeleton.bone_count(); ++m) {
    const skeleton::Bone& bone = clean.skeleton.bones()[m];
    const double truth =
        (clean.frames[0].positions_m.col(bone.child) - clean.frames[0].positions_m.col(bone.parent))
            .norm();
    estimator_error += std::abs(smoothed->back().bone_lengths_m[m] - truth);
    median_error += std::abs(raw_medians->back().bone_lengths_m[m] - truth);
  }
  EXPECT_LT(estimator_error, 0.5 * median_error);
}

TEST(RefineOffline, PeersReturnOneFramePerInputFrame) {
  synth::WalkOptions walk;
  walk.skeleton = "lower6";
  walk.duration_s = 3.0;
  walk.rate_hz = 30.0;
  const motion::Recording clean = *synth::Walk(walk);
  for (const char* name : {"rts", "butterworth"}) {
    OfflineOptions options;
    options.method = *ParseOfflineMethodName(name);
    options.streaming.nominal_rate_hz = 30.0;
    absl::StatusOr<std::vector<RefinedFrame>> out = RefineOffline(clean, options);
    ASSERT_THAT(out, IsOk()) << name;
    EXPECT_EQ(out->size(), clean.frames.size()) << name;
  }
  EXPECT_FALSE(IsOfflineMethodName("kf"));
}

}  // namespace
}  // namespace mocap::pipeline
