#include "core/optimise/bone_length_estimator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::optimise {
namespace {

using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;
using Options = BoneLengthEstimator::Options;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A pose whose bones have exactly these lengths, each in a random direction,
// built root-first along the tree.
motion::Positions PoseWithLengths(const skeleton::Skeleton& skeleton,
                                  const Eigen::VectorXd& lengths_m, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  motion::Positions pose = motion::Positions::Zero(3, skeleton.joint_count());
  pose.col(skeleton.root()) << normal(rng), 1.0, normal(rng);
  for (int joint : skeleton.topological_order()) {
    for (int m = 0; m < skeleton.bone_count(); ++m) {
      if (skeleton.bones()[m].child != joint) continue;
      const Eigen::Vector3d direction =
          Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
      pose.col(joint) = pose.col(skeleton.bones()[m].parent) + lengths_m[m] * direction;
    }
  }
  return pose;
}

// Noisy lengths around `true_m`: N(0, 1 cm²), and one frame in ten an outlier
// 30 cm too long, which the median must ignore.
Eigen::VectorXd NoisyLengths(const Eigen::VectorXd& true_m, std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Eigen::VectorXd lengths = true_m;
  for (int m = 0; m < lengths.size(); ++m) {
    lengths[m] += noise(rng) + (unit(rng) < 0.1 ? 0.3 : 0.0);
  }
  return lengths;
}

class BoneLengthEstimatorOnLower6 : public ::testing::Test {
 protected:
  skeleton::Skeleton lower6_ = *skeleton::BuiltIn("lower6");
  Eigen::VectorXd true_m_ = (Eigen::VectorXd(5) << 0.42, 0.40, 0.20, 0.43, 0.41).finished();

  BoneLengthEstimator Make(const Options& options, double rate_hz = 0.0) {
    absl::StatusOr<BoneLengthEstimator> estimator =
        BoneLengthEstimator::Create(lower6_, options, rate_hz);
    EXPECT_TRUE(estimator.ok()) << estimator.status();
    return *std::move(estimator);
  }
};

TEST_F(BoneLengthEstimatorOnLower6, ReturnsTheMedianOfTheWindowOnceCalibrated) {
  // (E1) against the median of the same lengths measured by core/motion's
  // BoneLengths and sorted here, for an odd and an even window.
  for (int window : {31, 30}) {
    Options options;
    options.window_frames = window;
    BoneLengthEstimator estimator = Make(options);
    std::mt19937_64 rng(window);
    std::vector<std::vector<double>> seen(5);
    for (int k = 0; k < window; ++k) {
      EXPECT_FALSE(estimator.ready());
      EXPECT_TRUE(estimator.lengths_m().array().isNaN().all()) << "frame " << k;
      const motion::Positions pose = PoseWithLengths(lower6_, NoisyLengths(true_m_, rng), rng);
      const Eigen::VectorXd measured = motion::BoneLengths(lower6_, pose);
      for (int m = 0; m < 5; ++m) seen[m].push_back(measured[m]);
      estimator.Add(pose);
    }
    ASSERT_TRUE(estimator.ready());
    for (int m = 0; m < 5; ++m) {
      std::sort(seen[m].begin(), seen[m].end());
      const double median = window % 2 == 1 ? seen[m][window / 2]
                                            : 0.5 * (seen[m][window / 2 - 1] + seen[m][window / 2]);
      EXPECT_DOUBLE_EQ(estimator.lengths_m()[m], median) << "bone " << m << " window " << window;
      // And the median shrugs off the 30 cm outliers: within 1 cm of the truth.
      EXPECT_NEAR(estimator.lengths_m()[m], true_m_[m], 0.01);
    }
  }
}

TEST_F(BoneLengthEstimatorOnLower6, MissingJointsDoNotCountForTheirBones) {
  Options options;
  options.window_frames = 3;
  BoneLengthEstimator estimator = Make(options);
  std::mt19937_64 rng(3);
  const int knee = lower6_.FindJoint("LeftKnee");
  // Bones at LeftKnee: LeftHip-LeftKnee (0) and LeftKnee-LeftAnkle (1).
  for (int k = 0; k < 3; ++k) {
    motion::Positions pose = PoseWithLengths(lower6_, true_m_, rng);
    if (k == 1) pose.col(knee).setConstant(kNaN);
    estimator.Add(pose);
  }
  EXPECT_EQ(estimator.sample_count(0), 2);
  EXPECT_EQ(estimator.sample_count(1), 2);
  EXPECT_EQ(estimator.sample_count(2), 3);
  EXPECT_FALSE(estimator.ready());
  EXPECT_FALSE(estimator.bone_ready(0));
  EXPECT_TRUE(estimator.bone_ready(2));
  EXPECT_TRUE(std::isnan(estimator.lengths_m()[0]));
  EXPECT_NEAR(estimator.lengths_m()[2], true_m_[2], 1e-12);

  // A Frame with confidence 0 at the ankle: bone 1 still waits, bone 0 completes.
  motion::Frame frame;
  frame.positions_m = PoseWithLengths(lower6_, true_m_, rng);
  frame.confidence = Eigen::VectorXd::Ones(6);
  frame.confidence[lower6_.FindJoint("LeftAnkle")] = 0.0;
  estimator.Add(frame);
  EXPECT_TRUE(estimator.bone_ready(0));
  EXPECT_FALSE(estimator.bone_ready(1));
  frame.confidence.resize(0);  // no confidence: every joint present
  estimator.Add(frame);
  EXPECT_TRUE(estimator.ready());
  EXPECT_TRUE(MatricesNear(estimator.lengths_m(), true_m_, 1e-12));
}

TEST_F(BoneLengthEstimatorOnLower6, FreezesOrTracksAfterCalibration) {
  std::mt19937_64 rng(5);
  Options options;
  options.window_frames = 5;
  BoneLengthEstimator frozen = Make(options);
  options.after_calibration = BoneLengthEstimator::AfterCalibration::kTrackMedian;
  options.tracking_step_m = 0.001;
  BoneLengthEstimator tracking = Make(options);
  for (int k = 0; k < 5; ++k) {
    const motion::Positions pose = PoseWithLengths(lower6_, true_m_, rng);
    frozen.Add(pose);
    tracking.Add(pose);
  }
  // Then the lengths jump by +2.5 cm on every bone (say a new subject).
  const Eigen::VectorXd longer = (true_m_.array() + 0.025).matrix();
  for (int k = 0; k < 10; ++k) {
    const motion::Positions pose = PoseWithLengths(lower6_, longer, rng);
    frozen.Add(pose);
    tracking.Add(pose);
  }
  EXPECT_TRUE(MatricesNear(frozen.lengths_m(), true_m_, 1e-12));
  // (E2): ten steps of δ = 1 mm toward the new length.
  EXPECT_TRUE(MatricesNear(tracking.lengths_m(), (true_m_.array() + 10 * 0.001).matrix(), 1e-12));
  for (int k = 0; k < 30; ++k) tracking.Add(PoseWithLengths(lower6_, longer, rng));
  // 25 steps of 1 mm reach it; from then on it dithers within one step of it.
  EXPECT_TRUE(MatricesNear(tracking.lengths_m(), longer, 0.001 + 1e-12));
}

TEST_F(BoneLengthEstimatorOnLower6, WindowInSecondsUsesTheRate) {
  Options options;
  options.window_s = 0.5;
  EXPECT_EQ(Make(options, 60.0).window_frames(), 30);  // 0.5 s · 60 Hz
  EXPECT_EQ(Make(options, 25.0).window_frames(), 13);  // ceil(12.5)
  EXPECT_THAT(BoneLengthEstimator::Create(lower6_, options, 0.0),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("rate_hz")));
}

TEST_F(BoneLengthEstimatorOnLower6, CopyIsACheckpointAndResetStartsOver) {
  Options options;
  options.window_frames = 9;
  BoneLengthEstimator estimator = Make(options);
  std::mt19937_64 rng(7);
  std::vector<motion::Positions> poses;
  for (int k = 0; k < 9; ++k)
    poses.push_back(PoseWithLengths(lower6_, NoisyLengths(true_m_, rng), rng));
  for (int k = 0; k < 4; ++k) estimator.Add(poses[k]);
  BoneLengthEstimator resumed = estimator;  // checkpoint mid-calibration
  for (int k = 4; k < 9; ++k) {
    estimator.Add(poses[k]);
    resumed.Add(poses[k]);
  }
  ASSERT_TRUE(estimator.ready());
  EXPECT_TRUE(MatricesNear(resumed.lengths_m(), estimator.lengths_m(), 0.0));
  estimator.Reset();
  EXPECT_FALSE(estimator.ready());
  EXPECT_EQ(estimator.sample_count(0), 0);
  EXPECT_TRUE(estimator.lengths_m().array().isNaN().all());
}

TEST_F(BoneLengthEstimatorOnLower6, ExportedStateImportsIntoAFreshEstimator) {
  Options options;
  options.window_frames = 9;
  options.after_calibration = BoneLengthEstimator::AfterCalibration::kRunningMean;
  BoneLengthEstimator estimator = Make(options);
  std::mt19937_64 rng(8);
  std::vector<motion::Positions> poses;
  for (int k = 0; k < 20; ++k)
    poses.push_back(PoseWithLengths(lower6_, NoisyLengths(true_m_, rng), rng));
  for (int k = 0; k < 6; ++k) estimator.Add(poses[k]);
  BoneLengthEstimator resumed = Make(options);  // fresh: nothing added
  ASSERT_TRUE(resumed.ImportState(estimator.ExportState()).ok());
  EXPECT_EQ(resumed.sample_count(2), estimator.sample_count(2));
  for (int k = 6; k < 20; ++k) {
    estimator.Add(poses[k]);
    resumed.Add(poses[k]);
  }
  ASSERT_TRUE(estimator.ready());
  EXPECT_TRUE(resumed.ready());
  EXPECT_TRUE(MatricesNear(resumed.lengths_m(), estimator.lengths_m(), 0.0));

  // Shapes of another window, and out-of-range counts, are refused and
  // leave the estimator as it was.
  BoneLengthEstimator::State state = estimator.ExportState();
  Options wider = options;
  wider.window_frames = 10;
  BoneLengthEstimator other = Make(wider);
  EXPECT_THAT(other.ImportState(state),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("shapes")));
  state.count[0] = 10;
  EXPECT_THAT(resumed.ImportState(state),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("count")));
  EXPECT_TRUE(resumed.ready());
  EXPECT_TRUE(MatricesNear(resumed.lengths_m(), estimator.lengths_m(), 0.0));
}

TEST(BoneLengthEstimator, CreateRejectsBadOptions) {
  const skeleton::Skeleton lower6 = *skeleton::BuiltIn("lower6");
  Options options;
  options.window_frames = 0;
  EXPECT_THAT(BoneLengthEstimator::Create(lower6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("window_frames")));
  options = {};
  options.window_s = -1.0;
  EXPECT_THAT(BoneLengthEstimator::Create(lower6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("window_s")));
  options = {};
  options.tracking_step_m = 0.0;
  EXPECT_THAT(BoneLengthEstimator::Create(lower6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("tracking_step_m")));
}

}  // namespace
}  // namespace mocap::optimise
