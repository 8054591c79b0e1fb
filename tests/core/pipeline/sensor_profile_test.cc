#include "core/pipeline/sensor_profile.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/noise/noise_model.h"
#include "core/pipeline/batch.h"
#include "core/skeleton/builtin.h"
#include "core/synth/walk.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::pipeline {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

TEST(SensorProfile, AwgnKeepsTheTunedDefaults) {
  const Options defaults = DefaultOptions({Method::kDefault, BoneLengthSource::kFromFilter});
  Options options = defaults;
  ASSERT_TRUE(ApplySensorProfile("awgn", options).ok());
  EXPECT_EQ(options.filter.model.process_noise, defaults.filter.model.process_noise);
  EXPECT_EQ(options.filter.measurement_noise.variances_m2,
            defaults.filter.measurement_noise.variances_m2);
  EXPECT_EQ(options.bone_debias_fraction, defaults.bone_debias_fraction);
}

TEST(SensorProfile, SetsTheSensorsNoiseIntoTheFilterAndTheBonePrior) {
  const SensorProfile kinect = *FindSensorProfile("kinect_v2");
  for (Method method : {Method::kKalman, Method::kDefault}) {
    Options options = DefaultOptions({method, BoneLengthSource::kFromFilter});
    ASSERT_TRUE(ApplySensorProfile("kinect_v2", options).ok());
    const double variance = kinect.measurement_sigma_m * kinect.measurement_sigma_m;
    EXPECT_DOUBLE_EQ(options.filter.measurement_noise.variances_m2[0], variance);
    EXPECT_EQ(options.bone_estimator.prior_sample_sigma_m, kinect.measurement_sigma_m);
    EXPECT_EQ(options.filter.model.process_noise,
              method == Method::kDefault ? kinect.projection_process_noise : kinect.process_noise);
    EXPECT_TRUE(options.Validate(*skeleton::BuiltIn("kinect_v2")).ok());
  }
}

TEST(SensorProfile, SmoothersGetTheirOwnProcessNoise) {
  const SensorProfile kinect = *FindSensorProfile("kinect_v2");
  ASSERT_GT(kinect.smoothing_process_noise, 0.0);
  ASSERT_LT(kinect.smoothing_process_noise, kinect.projection_process_noise);
  const skeleton::Skeleton skeleton = *skeleton::BuiltIn("kinect_v2");
  Options options = DefaultOptions({Method::kDefault, BoneLengthSource::kFromFilter});
  ASSERT_TRUE(ApplySensorProfile("kinect_v2", options).ok());
  EXPECT_EQ(options.smoothing_process_noise, kinect.smoothing_process_noise);
  // Causal: the filter keeps the causal q; with a lag window it runs the
  // smoothing q (the smoother shares the filter's model).
  EXPECT_EQ(Refiner::Create(skeleton, options)->filter_options().model.process_noise,
            kinect.projection_process_noise);
  options.lag_ms = 100;
  EXPECT_EQ(Refiner::Create(skeleton, options)->filter_options().model.process_noise,
            kinect.smoothing_process_noise);
  // awgn keeps the tuned defaults: no separate smoothing q.
  Options awgn = DefaultOptions({Method::kDefault, BoneLengthSource::kFromFilter});
  ASSERT_TRUE(ApplySensorProfile("awgn", awgn).ok());
  EXPECT_EQ(awgn.smoothing_process_noise, 0.0);
  options.smoothing_process_noise = -1.0;
  EXPECT_THAT(options.Validate(skeleton),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("smoothing_process_noise")));
}

TEST(SensorProfile, DepthSensorsLearnTheirNoiseForCausalOutputOnly) {
  // docs/methods.md, "Noise from the data": learned on the UI-PRMD tuning
  // trials, it helped the causal rows and not the smoothed ones.
  const skeleton::Skeleton skeleton = *skeleton::BuiltIn("kinect_v2");
  for (const char* name : {"kinect_v2", "azure_kinect", "orbbec"}) {
    Options options = DefaultOptions({Method::kDefault, BoneLengthSource::kFromFilter});
    ASSERT_TRUE(ApplySensorProfile(name, options).ok());
    EXPECT_TRUE(options.filter.adaptive_noise.measurement) << name;
    // It starts below the fixed σ (the exports' jitter is millimetres: docs/methods.md).
    EXPECT_GT(options.filter.adaptive_noise.start_sigma_m, 0.0) << name;
    EXPECT_LT(options.filter.adaptive_noise.start_sigma_m,
              std::sqrt(options.filter.measurement_noise.variances_m2[0]))
        << name;
    EXPECT_TRUE(Refiner::Create(skeleton, options)->filter_options().adaptive_noise.measurement);
    options.lag_ms = 100;
    EXPECT_FALSE(Refiner::Create(skeleton, options)->filter_options().adaptive_noise.measurement);
    options.smoothing_adaptive_noise = true;
    EXPECT_TRUE(Refiner::Create(skeleton, options)->filter_options().adaptive_noise.measurement);
  }
  for (const char* name : {"awgn", "optical"}) {
    Options options = DefaultOptions({Method::kDefault, BoneLengthSource::kFromFilter});
    ASSERT_TRUE(ApplySensorProfile(name, options).ok());
    EXPECT_FALSE(options.filter.adaptive_noise.measurement) << name;
  }
}

TEST(SensorProfile, OfflineTakesTheProfileAndTheRawMedianLengths) {
  OfflineOptions offline = DefaultOfflineOptions(OfflineMethod::kOffline);
  ASSERT_TRUE(ApplySensorProfile("kinect_v2", offline).ok());
  EXPECT_EQ(offline.streaming.bone_lengths, BoneLengthSource::kFromRaw);
  EXPECT_EQ(offline.streaming.smoothing_process_noise,
            FindSensorProfile("kinect_v2")->smoothing_process_noise);
  // The peers keep their own tuned values; awgn changes nothing.
  OfflineOptions rts = DefaultOfflineOptions(OfflineMethod::kRts);
  ASSERT_TRUE(ApplySensorProfile("kinect_v2", rts).ok());
  EXPECT_EQ(rts.streaming.filter.model.process_noise,
            DefaultOfflineOptions(OfflineMethod::kRts).streaming.filter.model.process_noise);
  OfflineOptions awgn = DefaultOfflineOptions(OfflineMethod::kOffline);
  ASSERT_TRUE(ApplySensorProfile("awgn", awgn).ok());
  EXPECT_EQ(awgn.streaming.bone_lengths, DefaultOfflineStreamingOptions().bone_lengths);
  EXPECT_THAT(ApplySensorProfile("kinect_v9", awgn),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("kinect_v9")));
}

// With a depth sensor's profile, offline holds every bone at the median of
// its raw lengths over the recording (median computed here from the input).
TEST(SensorProfile, OfflineBonesKeepTheRawMedian) {
  synth::WalkOptions walk;
  walk.skeleton = "lower6";
  walk.duration_s = 4.0;
  walk.rate_hz = 30.0;
  const motion::Recording clean = *synth::Walk(walk);
  noise::NoiseOptions noise;
  noise.model = noise::NoiseModel::kAwgn;
  noise.awgn.sigma_m = 0.01;
  const motion::Recording noisy = *noise::Corrupt(clean, noise, 5);
  OfflineOptions offline = DefaultOfflineOptions(OfflineMethod::kOffline);
  offline.streaming.nominal_rate_hz = 30.0;
  ASSERT_TRUE(ApplySensorProfile("kinect_v2", offline).ok());
  absl::StatusOr<std::vector<RefinedFrame>> out = RefineOffline(noisy, offline);
  ASSERT_THAT(out, IsOk());
  for (int m = 0; m < noisy.skeleton.bone_count(); ++m) {
    const skeleton::Bone& bone = noisy.skeleton.bones()[m];
    std::vector<double> lengths;
    for (const motion::Frame& frame : noisy.frames) {
      lengths.push_back(
          (frame.positions_m.col(bone.child) - frame.positions_m.col(bone.parent)).norm());
    }
    std::sort(lengths.begin(), lengths.end());
    const size_t n = lengths.size();
    const double median = n % 2 ? lengths[n / 2] : 0.5 * (lengths[n / 2 - 1] + lengths[n / 2]);
    // Within the projection's tolerance (1e-5 m) of the raw median, every frame.
    for (const RefinedFrame& frame : *out) {
      ASSERT_NEAR(frame.bone_lengths_m[m], median, 2e-5) << bone.name;
    }
  }
}

TEST(SensorProfile, EachSkeletonHasItsDefaultAndUnknownNamesAreRefused) {
  EXPECT_EQ(DefaultSensorFor(*skeleton::BuiltIn("kinect_v2")), "kinect_v2");
  EXPECT_EQ(DefaultSensorFor(*skeleton::BuiltIn("azure_kinect")), "azure_kinect");
  EXPECT_EQ(DefaultSensorFor(*skeleton::BuiltIn("cmu21")), "awgn");
  for (const std::string& name : SensorProfileNames()) EXPECT_TRUE(FindSensorProfile(name).ok());
  Options options;
  EXPECT_THAT(ApplySensorProfile("kinect_v9", options),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("unknown sensor profile 'kinect_v9'; known: awgn, kinect_v2")));
}

}  // namespace
}  // namespace mocap::pipeline
