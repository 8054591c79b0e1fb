#include "core/noise/noise_model.h"

#include <random>
#include <string>

#include "core/synth/walk.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::noise {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

motion::Recording ShortWalk() {
  synth::WalkOptions options;
  options.duration_s = 2.0;
  options.rate_hz = 30.0;
  return *synth::Walk(options);
}

TEST(ParseNoiseModel, KnowsTheThreeNamesAndRoundTrips) {
  for (NoiseModel model : {NoiseModel::kNone, NoiseModel::kAwgn, NoiseModel::kDmocap}) {
    absl::StatusOr<NoiseModel> parsed = ParseNoiseModel(NoiseModelName(model));
    ASSERT_THAT(parsed, IsOk());
    EXPECT_EQ(*parsed, model);
  }
  EXPECT_EQ(NoiseModelName(NoiseModel::kDmocap), "dmocap");
  EXPECT_EQ(*ParseNoiseModel("awgn"), NoiseModel::kAwgn);
  EXPECT_THAT(ParseNoiseModel("gaussian"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("none, awgn, dmocap")));
  EXPECT_THAT(ParseNoiseModel("AWGN"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("AWGN")));
}

TEST(Corrupt, NoneReturnsTheCleanRecording) {
  const motion::Recording clean = ShortWalk();
  absl::StatusOr<motion::Recording> same = Corrupt(clean, NoiseOptions{}, 1);
  ASSERT_THAT(same, IsOk());
  EXPECT_EQ(same->source, clean.source);
  ASSERT_EQ(same->frame_count(), clean.frame_count());
  for (int k = 0; k < clean.frame_count(); ++k) {
    EXPECT_TRUE(MatricesNear(same->frames[k].positions_m, clean.frames[k].positions_m, 0.0));
  }
}

TEST(Corrupt, IsTheModelRunWithAnEngineSeededBySeed) {
  const motion::Recording clean = ShortWalk();
  NoiseOptions options;
  options.model = NoiseModel::kAwgn;
  absl::StatusOr<motion::Recording> awgn = Corrupt(clean, options, 5);
  std::mt19937_64 awgn_engine(5);
  absl::StatusOr<motion::Recording> awgn_direct = AddAwgn(clean, options.awgn, awgn_engine);
  options.model = NoiseModel::kDmocap;
  absl::StatusOr<motion::Recording> dmocap = Corrupt(clean, options, 5);
  std::mt19937_64 dmocap_engine(5);
  absl::StatusOr<DmocapCorruption> dmocap_direct = AddDmocap(clean, options.dmocap, dmocap_engine);
  ASSERT_THAT(awgn, IsOk());
  ASSERT_THAT(awgn_direct, IsOk());
  ASSERT_THAT(dmocap, IsOk());
  ASSERT_THAT(dmocap_direct, IsOk());
  EXPECT_EQ(awgn->source, clean.source + "+awgn:seed=5");
  EXPECT_EQ(dmocap->source, clean.source + "+dmocap:seed=5");
  for (int k = 0; k < clean.frame_count(); ++k) {
    EXPECT_TRUE(MatricesNear(awgn->frames[k].positions_m, awgn_direct->frames[k].positions_m, 0.0));
    EXPECT_TRUE(MatricesNear(dmocap->frames[k].positions_m,
                             dmocap_direct->recording.frames[k].positions_m, 0.0));
    EXPECT_TRUE(MatricesNear(dmocap->frames[k].confidence,
                             dmocap_direct->recording.frames[k].confidence, 0.0));
  }
}

TEST(Corrupt, RejectsTheChosenModelsInvalidOptions) {
  const motion::Recording clean = ShortWalk();
  NoiseOptions options;
  options.awgn.sigma_m = -1.0;
  EXPECT_THAT(Corrupt(clean, options, 1), IsOk());  // kNone does not read awgn
  options.model = NoiseModel::kAwgn;
  EXPECT_THAT(Corrupt(clean, options, 1),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("sigma_m")));
  options.model = NoiseModel::kDmocap;
  options.dmocap.depth_axis = -1;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("depth_axis")));
}

}  // namespace
}  // namespace mocap::noise
