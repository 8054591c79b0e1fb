// Encode / Decode of BoneLengthEstimator::State: round-trips fresh, part
// calibrated and calibrated states (window, counts, E3 sums, E5 moments),
// refuses every truncation, another shape and counts out of range.
#include "core/optimise/bone_length_estimator_codec.h"

#include <limits>
#include <random>
#include <string>
#include <utility>

#include "core/base/byte_codec.h"
#include "core/skeleton/builtin.h"
#include "gtest/gtest.h"
#include "tests/testing/codec_round_trip.h"

namespace mocap::optimise {
namespace {

using ::mocap::testing::CodecRoundTrips;
using State = BoneLengthEstimator::State;

constexpr int kWindow = 10;  // N

BoneLengthEstimator::Options EstimatorOptions() {
  BoneLengthEstimator::Options options;
  options.window_frames = kWindow;
  options.after_calibration = BoneLengthEstimator::AfterCalibration::kRunningMean;
  return options;
}

// After `frames` noisy lower6 poses (a standing pose plus N(0, 2 cm) per
// coordinate, seeded), one joint missing every 4th frame.
BoneLengthEstimator Estimated(int frames) {
  const skeleton::Skeleton lower6 = *skeleton::BuiltIn("lower6");
  BoneLengthEstimator estimator = *BoneLengthEstimator::Create(lower6, EstimatorOptions());
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (int k = 0; k < frames; ++k) {
    motion::Positions pose(3, 6);
    for (int j = 0; j < 6; ++j) {
      pose.col(j) << 0.1 * (j % 2 ? 1 : -1), 1.0 - 0.4 * (j / 2), 0.0;
      for (int i = 0; i < 3; ++i) pose(i, j) += noise(rng);
    }
    if (k % 4 == 0) pose(0, 3) = std::numeric_limits<double>::quiet_NaN();
    estimator.Add(pose);
  }
  return estimator;
}

std::string Bytes(const State& state) {
  base::ByteWriter out;
  Encode(state, out);
  return std::move(out).Release();
}

bool Decodes(const std::string& bytes, State shape) {
  base::ByteReader in(bytes);
  return Decode(in, shape) && in.empty();
}

TEST(BoneLengthEstimatorCodec, StatesRoundTripFreshPartAndFullyCalibrated) {
  const State shape = Estimated(0).ExportState();
  for (int frames : {0, 4, 30}) {
    const BoneLengthEstimator estimator = Estimated(frames);
    // 30 frames: every bone has its N = 10 lengths (joint 3's bones after 13).
    EXPECT_EQ(estimator.ready(), frames == 30);
    EXPECT_TRUE(CodecRoundTrips(estimator.ExportState(), shape)) << frames << " frames";
  }
}

TEST(BoneLengthEstimatorCodec, AnotherShapeAndCountsOutOfRangeAreRefused) {
  const State good = Estimated(12).ExportState();
  const State shape = Estimated(0).ExportState();
  EXPECT_TRUE(Decodes(Bytes(good), shape));
  BoneLengthEstimator::Options wider = EstimatorOptions();
  wider.window_frames = kWindow + 1;
  EXPECT_FALSE(
      Decodes(Bytes(good),
              BoneLengthEstimator::Create(*skeleton::BuiltIn("lower6"), wider)->ExportState()));
  State over = good;
  over.count[0] = kWindow + 1;  // a window count in [0, N]
  EXPECT_FALSE(Decodes(Bytes(over), shape));
  State negative = good;
  negative.sum_count[1] = -1;  // n_m ≥ 0
  EXPECT_FALSE(Decodes(Bytes(negative), shape));
  State full = good;
  full.count[0] = kWindow;  // the edge is accepted
  EXPECT_TRUE(Decodes(Bytes(full), shape));
}

}  // namespace
}  // namespace mocap::optimise
