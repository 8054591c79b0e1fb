#include "core/motion/motion.h"

#include "core/skeleton/builtin.h"
#include "gtest/gtest.h"

namespace mocap::motion {
namespace {

TEST(UniformTimeUs, RoundsToTheMicrosecond) {
  // 120 Hz: 1e6/120 = 8333.33 µs per frame.
  EXPECT_EQ(UniformTimeUs(0, 120.0), 0);
  EXPECT_EQ(UniformTimeUs(1, 120.0), 8333);
  EXPECT_EQ(UniformTimeUs(2, 120.0), 16667);
  EXPECT_EQ(UniformTimeUs(120, 120.0), 1000000);
}

TEST(Decimate, KeepsEveryNthFrameAndItsTime) {
  Recording take{*skeleton::BuiltIn("lower6"), {}, 120.0, "test"};
  for (int k = 0; k < 10; ++k) take.frames.push_back(Frame::Zero(6, UniformTimeUs(k, 120.0)));
  Recording slow = Decimate(take, 4);
  ASSERT_EQ(slow.frame_count(), 3);  // frames 0, 4, 8
  EXPECT_EQ(slow.frames[1].capture_time_us, UniformTimeUs(4, 120.0));
  EXPECT_DOUBLE_EQ(slow.nominal_rate_hz, 30.0);
  EXPECT_NEAR(slow.duration_s(), 8.0 / 120.0, 1e-6);
}

TEST(BoneLengths, AreDistancesBetweenParentAndChild) {
  skeleton::Skeleton lower6 = *skeleton::BuiltIn("lower6");
  Positions p = Positions::Zero(3, 6);
  p.col(3) << 0.3, 0.0, 0.0;   // RightHip: pelvis width 0.3
  p.col(1) << 0.0, -0.4, 0.0;  // LeftKnee: thigh 0.4
  p.col(2) << 0.0, -0.4, 0.4;  // LeftAnkle: shank 0.4
  Eigen::VectorXd lengths = BoneLengths(lower6, p);
  ASSERT_EQ(lengths.size(), 5);
  // Bones in child order: LeftKnee, LeftAnkle, RightHip, RightKnee, RightAnkle.
  EXPECT_DOUBLE_EQ(lengths[0], 0.4);
  EXPECT_DOUBLE_EQ(lengths[1], 0.4);
  EXPECT_DOUBLE_EQ(lengths[2], 0.3);
  EXPECT_DOUBLE_EQ(lengths[3], 0.3);  // RightKnee at origin, RightHip at 0.3
}

}  // namespace
}  // namespace mocap::motion
