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

// --- (E4) the whole-skeleton prior -------------------------------------------

class BoneLengthEstimatorPriorOnCmu21 : public ::testing::Test {
 protected:
  skeleton::Skeleton cmu21_ = *skeleton::BuiltIn("cmu21");
  std::vector<double> ratios_ = BoneLengthEstimator::BuiltInBoneRatios(cmu21_);

  BoneLengthEstimator Make(const Options& options) {
    absl::StatusOr<BoneLengthEstimator> estimator = BoneLengthEstimator::Create(cmu21_, options);
    EXPECT_TRUE(estimator.ok()) << estimator.status();
    return *std::move(estimator);
  }
  // ν of (E4), written out here: λ (v/Π + 1.5 v²/Π²), v = 2σ_s².
  static double Nu(double prior_m2, double weight, double sigma_m) {
    const double v = 2.0 * sigma_m * sigma_m;
    return weight * (v / prior_m2 + 1.5 * (v / prior_m2) * (v / prior_m2));
  }
};

TEST_F(BoneLengthEstimatorPriorOnCmu21, TableCoversCmu21SumsToOneAndIsSymmetric) {
  ASSERT_EQ(static_cast<int>(ratios_.size()), cmu21_.bone_count());
  double sum = 0.0;
  for (int m = 0; m < cmu21_.bone_count(); ++m) {
    ASSERT_TRUE(std::isfinite(ratios_[m])) << cmu21_.bones()[m].name;
    sum += ratios_[m];
  }
  // Shares of the summed length, rounded to 5 decimals in the table.
  EXPECT_NEAR(sum, 1.0, 1e-4);
  // cmu21 lists the left leg (bones 1-3) and the right leg (5-7) alike.
  for (int m : {1, 2, 3}) EXPECT_EQ(ratios_[m], ratios_[m + 4]) << cmu21_.bones()[m].name;
  // A skeleton whose bone names no table knows gets none.
  EXPECT_TRUE(BoneLengthEstimator::BuiltInBoneRatios(
                  *skeleton::Skeleton::Create("arm", {"Shoulder", "Elbow", "Wrist"}, {-1, 0, 1}))
                  .empty());
}

TEST_F(BoneLengthEstimatorPriorOnCmu21, GivesLengthsFromTheFirstFrame) {
  // A body with exactly the table's proportions, 4.2 m of bones in all: one
  // noiseless frame gives the scale (E4a), and prior and data agree, so (E4c)
  // and (E4e) return the true lengths at once.
  Eigen::VectorXd true_m(cmu21_.bone_count());
  for (int m = 0; m < cmu21_.bone_count(); ++m) true_m[m] = 4.2 * ratios_[m];
  Options options;
  options.prior_weight = 1000.0;
  options.symmetry_weight = 3000.0;
  BoneLengthEstimator estimator = Make(options);
  EXPECT_TRUE(estimator.uses_prior());
  EXPECT_TRUE(estimator.lengths_m().array().isNaN().all());
  std::mt19937_64 rng(11);
  estimator.Add(PoseWithLengths(cmu21_, true_m, rng));
  EXPECT_TRUE(MatricesNear(estimator.lengths_m(), true_m, 1e-12));
  EXPECT_FALSE(estimator.ready());  // gating starts once every bone has N samples
}

TEST_F(BoneLengthEstimatorPriorOnCmu21, ShrinksEachBoneTowardsTheScaledPriorAsE4cSays) {
  // Lengths off the table's proportions; without symmetry each bone is (E4c)
  // of its own samples, recomputed here from the definition.
  Eigen::VectorXd true_m(cmu21_.bone_count());
  for (int m = 0; m < cmu21_.bone_count(); ++m) true_m[m] = 4.0 * ratios_[m] * (1.0 + 0.01 * m);
  Options options;
  options.prior_weight = 500.0;
  options.prior_sample_sigma_m = 0.05;
  BoneLengthEstimator estimator = Make(options);
  std::mt19937_64 rng(12);
  const int frames = 7;
  for (int k = 0; k < frames; ++k) estimator.Add(PoseWithLengths(cmu21_, true_m, rng));
  Eigen::VectorXd share(cmu21_.bone_count());
  double numerator = 0.0, denominator = 0.0;  // (E4a) with n_m = 7 for every bone
  for (int m = 0; m < cmu21_.bone_count(); ++m) {
    numerator += frames * true_m[m] * true_m[m];
    denominator += frames * ratios_[m] * ratios_[m];
  }
  for (int m = 0; m < cmu21_.bone_count(); ++m) {
    const double prior_m2 = numerator / denominator * ratios_[m] * ratios_[m];
    const double nu = Nu(prior_m2, 500.0, 0.05);
    const double expected =
        std::sqrt((frames * true_m[m] * true_m[m] + nu * prior_m2) / (frames + nu));
    EXPECT_NEAR(estimator.lengths_m()[m], expected, 1e-12) << cmu21_.bones()[m].name;
    // The data's share (L̄² − Π)/(L² − Π) is n/(n + ν): in (0, 1), and larger
    // for a long bone (the thigh, 1) than for a short one (the left hand, 15).
    share[m] = (estimator.lengths_m()[m] * estimator.lengths_m()[m] - prior_m2) /
               (true_m[m] * true_m[m] - prior_m2);
    EXPECT_GT(share[m], 0.0);
    EXPECT_LT(share[m], 1.0);
  }
  EXPECT_GT(share[1], share[15]);
}

TEST_F(BoneLengthEstimatorPriorOnCmu21, SymmetryPoolsTwinsAsE4deSays) {
  // Symmetry only (no table): a left thigh of 0.40 m and a right one of 0.43 m.
  // Each bone is (E4e) around the pair mean (E4d), recomputed here; with many
  // samples each keeps its own length, with a huge weight both take the pooled one.
  Eigen::VectorXd true_m = Eigen::VectorXd::Constant(cmu21_.bone_count(), 0.2);
  true_m[1] = 0.40;  // LeftUpLeg-LeftLeg
  true_m[5] = 0.43;  // RightUpLeg-RightLeg
  ASSERT_EQ(cmu21_.bones()[1].name, "LeftUpLeg-LeftLeg");
  ASSERT_EQ(cmu21_.bones()[5].name, "RightUpLeg-RightLeg");
  std::mt19937_64 rng(13);
  for (double weight : {50.0, 1e9}) {
    Options options;
    options.symmetry_weight = weight;
    BoneLengthEstimator estimator = Make(options);
    const int frames = 5;
    for (int k = 0; k < frames; ++k) estimator.Add(PoseWithLengths(cmu21_, true_m, rng));
    const double pooled_m2 = 0.5 * (0.40 * 0.40 + 0.43 * 0.43);
    const double nu = Nu(pooled_m2, weight, 0.07);
    const double w = frames * nu / (frames + nu);
    const double mu_m2 = (w * 0.40 * 0.40 + w * 0.43 * 0.43) / (2.0 * w);
    for (auto [m, length] : {std::pair{1, 0.40}, std::pair{5, 0.43}}) {
      const double expected = std::sqrt((frames * length * length + nu * mu_m2) / (frames + nu));
      EXPECT_NEAR(estimator.lengths_m()[m], expected, 1e-12) << "weight " << weight;
    }
    if (weight > 1e6) {
      EXPECT_NEAR(estimator.lengths_m()[1], std::sqrt(pooled_m2), 1e-6);
    }
    EXPECT_NEAR(estimator.lengths_m()[8], 0.2, 1e-12);  // Hips-Spine has no twin
  }
}

TEST_F(BoneLengthEstimatorPriorOnCmu21, NoisyLengthsConvergeAndTheStateResumes) {
  // Noisy samples (1 cm, and outliers of 30 cm that the gate drops once a bone
  // has N samples): after 400 frames every bone is within 1 cm of the truth, and
  // an estimator resumed from the exported state halfway ends bit-identical.
  Eigen::VectorXd true_m(cmu21_.bone_count());
  for (int m = 0; m < cmu21_.bone_count(); ++m) true_m[m] = 4.0 * ratios_[m] * (1.0 + 0.005 * m);
  Options options;
  options.prior_weight = 1000.0;
  options.symmetry_weight = 3000.0;
  options.window_frames = 10;
  BoneLengthEstimator estimator = Make(options);
  BoneLengthEstimator resumed = Make(options);
  std::mt19937_64 rng(14);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int k = 0; k < 400; ++k) {
    Eigen::VectorXd lengths = true_m;
    for (int m = 0; m < lengths.size(); ++m) {
      lengths[m] += noise(rng) + (k >= 10 && unit(rng) < 0.1 ? 0.3 : 0.0);
    }
    const motion::Positions pose = PoseWithLengths(cmu21_, lengths, rng);
    estimator.Add(pose);
    if (k == 200) {
      ASSERT_TRUE(resumed.ImportState(estimator.ExportState()).ok());
    }
    if (k > 200) resumed.Add(pose);
  }
  EXPECT_TRUE(estimator.ready());
  EXPECT_TRUE(MatricesNear(estimator.lengths_m(), true_m, 0.01));
  EXPECT_TRUE(MatricesNear(resumed.lengths_m(), estimator.lengths_m(), 0.0));
}

TEST(BoneLengthEstimator, CreateRejectsBadPriorOptions) {
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  Options options;
  options.prior_weight = -1.0;
  EXPECT_THAT(BoneLengthEstimator::Create(cmu21, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("prior_weight")));
  options = {};
  options.symmetry_weight = std::numeric_limits<double>::infinity();
  EXPECT_THAT(BoneLengthEstimator::Create(cmu21, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("symmetry_weight")));
  options = {};
  options.prior_sample_sigma_m = 0.0;
  EXPECT_THAT(BoneLengthEstimator::Create(cmu21, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("prior_sample_sigma_m")));
  // Without a weight, or on a skeleton with neither a table nor twins, no prior runs.
  EXPECT_FALSE(BoneLengthEstimator::Create(cmu21, Options{})->uses_prior());
  options = {};
  options.prior_weight = 10.0;
  const skeleton::Skeleton arm =
      *skeleton::Skeleton::Create("arm", {"Shoulder", "Elbow", "Wrist"}, {-1, 0, 1});
  EXPECT_FALSE(BoneLengthEstimator::Create(arm, options)->uses_prior());
}

}  // namespace
}  // namespace mocap::optimise

namespace mocap::optimise {
namespace {

// Item 3 of the real-data work: a real Kinect's skeleton (1 cm of jitter)
// debiased with the covariances of a filter that assumes 7 cm shrank feet,
// hands and thumbs by 98-99 %. The range guard (E5)-(E6) makes that
// impossible: every bone stays within the range its own samples support,
// close to its true length, however large the covariances handed in.
TEST(BoneLengthEstimator, TheRangeGuardStopsDebiasingFromCollapsingShortBones) {
  const skeleton::Skeleton skeleton = *skeleton::BuiltIn("kinect_v2");
  std::mt19937_64 rng(11);
  std::normal_distribution<double> jitter(0.0, 0.01);
  Eigen::VectorXd lengths = Eigen::VectorXd::Constant(skeleton.bone_count(), 0.25);
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    const std::string& name = skeleton.bones()[m].name;
    if (name.find("Thumb") != std::string::npos || name.find("HandTip") != std::string::npos ||
        name.find("Foot") != std::string::npos) {
      lengths[m] = 0.05;
    }
  }
  const std::vector<Eigen::Matrix3d> claimed(skeleton.joint_count(),
                                             Eigen::Matrix3d::Identity() * 0.07 * 0.07);
  for (bool guard : {false, true}) {
    Options options;
    options.window_frames = 10;
    options.after_calibration = BoneLengthEstimator::AfterCalibration::kRunningMean;
    options.gate_m = 1.0;
    options.range_guard = guard;
    BoneLengthEstimator estimator = *BoneLengthEstimator::Create(skeleton, options);
    for (int k = 0; k < 300; ++k) {
      motion::Positions pose = PoseWithLengths(skeleton, lengths, rng);
      for (int j = 0; j < pose.cols(); ++j) {
        for (int i = 0; i < 3; ++i) pose(i, j) += jitter(rng);
      }
      estimator.ObserveRaw(pose);
      estimator.Add(pose, claimed, 1.0);
    }
    for (int m = 0; m < skeleton.bone_count(); ++m) {
      if (lengths[m] != 0.05) continue;
      if (!guard) {
        // Without it the claimed 2·3·(7 cm)² exceeds the 5 cm bone's square: 0.
        EXPECT_LT(estimator.lengths_m()[m], 0.01) << skeleton.bones()[m].name;
        continue;
      }
      const auto [lower, upper] = estimator.SupportedRange(m);
      EXPECT_GE(estimator.lengths_m()[m], lower - 1e-12);
      EXPECT_LE(estimator.lengths_m()[m], upper + 1e-12);
      // (E6)'s lower bound is m_u less the larger of 3 · 1.5 v̄ (v̄ the true
      // 2 · (1 cm)² per coordinate, from the long bones) and the bone's own
      // spread sqrt(V_u) ≈ 2 L sqrt(2v) (= 1.4e-3 m² here), and its sampling
      // error: L² ≥ 0.0031 − 0.0014 − 2·0.0014/sqrt(300) ≈ 0.0016 m², 4 cm.
      // Not the truth, but no collapse: at least 70 % of the 5 cm remain.
      EXPECT_GT(estimator.lengths_m()[m], 0.035) << skeleton.bones()[m].name;
      EXPECT_LT(estimator.lengths_m()[m], 0.055) << skeleton.bones()[m].name;
    }
  }
}

TEST(BoneLengthEstimator, EverySensorSkeletonHasAPublishedProportionPrior) {
  // Winter's segment-to-stature table covers every bone of the sensor
  // skeletons; the shares sum to 1 and the thigh is the longest segment.
  for (const char* name : {"kinect_v2", "azure_kinect", "lower6"}) {
    const skeleton::Skeleton skeleton = *skeleton::BuiltIn(name);
    const std::vector<double> ratios = BoneLengthEstimator::BuiltInBoneRatios(skeleton);
    ASSERT_EQ(static_cast<int>(ratios.size()), skeleton.bone_count()) << name;
    double sum = 0.0, longest = 0.0;
    std::string longest_bone;
    for (int m = 0; m < skeleton.bone_count(); ++m) {
      ASSERT_TRUE(std::isfinite(ratios[m])) << name << " " << skeleton.bones()[m].name;
      sum += ratios[m];
      if (ratios[m] > longest) {
        longest = ratios[m];
        longest_bone = skeleton.bones()[m].name;
      }
    }
    EXPECT_NEAR(sum, 1.0, 1e-12) << name;
    EXPECT_THAT(longest_bone,
                ::testing::AnyOf(::testing::HasSubstr("Knee"), ::testing::HasSubstr("KNEE")))
        << name;
  }
}

}  // namespace
}  // namespace mocap::optimise
