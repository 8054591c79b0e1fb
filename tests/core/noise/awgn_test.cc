#include "core/noise/awgn.h"

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::noise {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

// J joints in a chain, K frames at 30 Hz, every joint at (k, j, 1) cm so that
// a copy error would show.
motion::Recording Chain(int joint_count, int frame_count) {
  std::vector<std::string> names;
  std::vector<int> parents;
  for (int j = 0; j < joint_count; ++j) {
    names.push_back("J" + std::to_string(j));
    parents.push_back(j - 1);
  }
  motion::Recording recording{
      *skeleton::Skeleton::Create("chain", names, parents), {}, 30.0, "test"};
  for (int k = 0; k < frame_count; ++k) {
    motion::Frame frame = motion::Frame::Zero(joint_count, motion::UniformTimeUs(k, 30.0));
    for (int j = 0; j < joint_count; ++j) frame.positions_m.col(j) << 0.01 * k, 0.01 * j, 0.01;
    frame.confidence[0] = 0.5;
    recording.frames.push_back(frame);
  }
  return recording;
}

TEST(AddAwgn, ErrorsHaveZeroMeanAndSigmaPerAxis) {
  const motion::Recording clean = Chain(10, 20000);
  std::mt19937_64 engine(1);
  absl::StatusOr<motion::Recording> noisy = AddAwgn(clean, AwgnOptions{}, engine);
  ASSERT_THAT(noisy, IsOk());
  // n = K·J samples per axis: the mean has SE σ/√n, the SD about σ/√(2n).
  const double n = 20000.0 * 10.0;
  const double sigma_m = 0.07;
  for (int d = 0; d < 3; ++d) {
    double sum = 0.0, sum_squares = 0.0;
    for (int k = 0; k < clean.frame_count(); ++k) {
      for (int j = 0; j < 10; ++j) {
        const double e = noisy->frames[k].positions_m(d, j) - clean.frames[k].positions_m(d, j);
        sum += e;
        sum_squares += e * e;
      }
    }
    const double mean = sum / n;
    const double sd = std::sqrt(sum_squares / n - mean * mean);
    EXPECT_NEAR(mean, 0.0, 4.0 * sigma_m / std::sqrt(n)) << "axis " << d;
    EXPECT_NEAR(sd, sigma_m, 4.0 * sigma_m / std::sqrt(2.0 * n)) << "axis " << d;
  }
}

TEST(AddAwgn, ErrorsAreUncorrelatedAcrossFramesAndAxes) {
  const motion::Recording clean = Chain(10, 20000);
  std::mt19937_64 engine(2);
  absl::StatusOr<motion::Recording> noisy = AddAwgn(clean, AwgnOptions{0.05}, engine);
  ASSERT_THAT(noisy, IsOk());
  // Sample correlations of independent N(0, σ²) pairs have SE 1/√n.
  double lag1 = 0.0, xy = 0.0, squares = 0.0;
  int pairs = 0;
  for (int k = 1; k < clean.frame_count(); ++k) {
    for (int j = 0; j < 10; ++j) {
      const Eigen::Vector3d e =
          noisy->frames[k].positions_m.col(j) - clean.frames[k].positions_m.col(j);
      const Eigen::Vector3d before =
          noisy->frames[k - 1].positions_m.col(j) - clean.frames[k - 1].positions_m.col(j);
      lag1 += e.x() * before.x();
      xy += e.x() * e.y();
      squares += e.x() * e.x();
      ++pairs;
    }
  }
  EXPECT_NEAR(lag1 / squares, 0.0, 4.0 / std::sqrt(pairs));
  EXPECT_NEAR(xy / squares, 0.0, 4.0 / std::sqrt(pairs));
}

TEST(AddAwgn, KeepsTimesConfidenceAndSkeletonAndIsDeterministic) {
  const motion::Recording clean = Chain(4, 50);
  std::mt19937_64 engine_a(9), engine_b(9), engine_c(10);
  const motion::Recording a = *AddAwgn(clean, AwgnOptions{}, engine_a);
  const motion::Recording b = *AddAwgn(clean, AwgnOptions{}, engine_b);
  const motion::Recording c = *AddAwgn(clean, AwgnOptions{}, engine_c);
  EXPECT_EQ(a.skeleton.name(), "chain");
  EXPECT_EQ(a.nominal_rate_hz, clean.nominal_rate_hz);
  ASSERT_EQ(a.frame_count(), clean.frame_count());
  double largest_difference_m = 0.0;
  for (int k = 0; k < clean.frame_count(); ++k) {
    EXPECT_EQ(a.frames[k].capture_time_us, clean.frames[k].capture_time_us);
    EXPECT_TRUE(MatricesNear(a.frames[k].confidence, clean.frames[k].confidence, 0.0));
    EXPECT_TRUE(MatricesNear(a.frames[k].positions_m, b.frames[k].positions_m, 0.0));
    largest_difference_m =
        std::max(largest_difference_m,
                 (a.frames[k].positions_m - c.frames[k].positions_m).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(largest_difference_m, 0.01);
}

TEST(AddAwgn, ZeroSigmaLeavesThePositions) {
  const motion::Recording clean = Chain(3, 5);
  std::mt19937_64 engine(1);
  const motion::Recording same = *AddAwgn(clean, AwgnOptions{0.0}, engine);
  for (int k = 0; k < clean.frame_count(); ++k) {
    EXPECT_TRUE(MatricesNear(same.frames[k].positions_m, clean.frames[k].positions_m, 0.0));
  }
}

TEST(AddAwgn, RejectsBadSigmaAndMisshapenFrames) {
  motion::Recording clean = Chain(3, 5);
  std::mt19937_64 engine(1);
  EXPECT_THAT(AddAwgn(clean, AwgnOptions{-0.1}, engine),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("sigma_m")));
  EXPECT_THAT(AddAwgn(clean, AwgnOptions{std::nan("")}, engine),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("sigma_m")));
  clean.frames[2].positions_m = motion::Positions::Zero(3, 2);
  EXPECT_THAT(AddAwgn(clean, AwgnOptions{}, engine),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 2")));
}

}  // namespace
}  // namespace mocap::noise
