#include "core/pipeline/sensor_profile.h"

#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::pipeline {
namespace {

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
