#include "core/optimise/bone_objective.h"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "Eigen/Cholesky"
#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/optimise/test_poses.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::optimise {
namespace {

using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class BoneObjectiveOnCmu21 : public ::testing::Test {
 protected:
  skeleton::Skeleton cmu21_ = *skeleton::BuiltIn("cmu21");
  motion::Positions truth_ = testing::StrideCmu21(cmu21_);
  Eigen::VectorXd reference_m_ = motion::BoneLengths(cmu21_, truth_);
};

TEST_F(BoneObjectiveOnCmu21, BoneDeviationIsTheSumOfAbsoluteLengthErrors) {
  // (23) against the lengths of core/motion's BoneLengths, an independent
  // computation over the same bones.
  BoneObjective objective = *BoneObjective::Create(cmu21_, {});
  ASSERT_EQ(objective.dimension(), 63);
  ASSERT_TRUE(objective.SetReferenceLengths(reference_m_).ok());
  EXPECT_DOUBLE_EQ(objective(testing::Stack(truth_)), 0.0);
  std::mt19937_64 rng(3);
  const motion::Positions noisy = testing::AddNoise(truth_, 0.03, rng);
  const double expected = (motion::BoneLengths(cmu21_, noisy) - reference_m_).cwiseAbs().sum();
  EXPECT_NEAR(objective.BoneDeviation(testing::Stack(noisy)), expected, 1e-12);
  EXPECT_NEAR(objective(testing::Stack(noisy)), expected, 1e-12);
  // (24) FV = 1/(S + 1): 1 at the reference, below it elsewhere.
  EXPECT_DOUBLE_EQ(BoneObjective::FitnessValue(0.0), 1.0);
  EXPECT_DOUBLE_EQ(BoneObjective::FitnessValue(expected), 1.0 / (expected + 1.0));
}

TEST_F(BoneObjectiveOnCmu21, NaNReferencesLeaveBonesOut) {
  BoneObjective objective = *BoneObjective::Create(cmu21_, {});
  std::mt19937_64 rng(5);
  const motion::Positions noisy = testing::AddNoise(truth_, 0.03, rng);
  const Eigen::VectorXd errors = (motion::BoneLengths(cmu21_, noisy) - reference_m_).cwiseAbs();
  // Freshly created: every bone unconstrained.
  EXPECT_EQ(objective(testing::Stack(noisy)), 0.0);
  Eigen::VectorXd reference = reference_m_;
  reference[0] = kNaN;
  reference[7] = kNaN;
  ASSERT_TRUE(objective.SetReferenceLengths(reference).ok());
  EXPECT_NEAR(objective(testing::Stack(noisy)), errors.sum() - errors[0] - errors[7], 1e-12);
}

TEST_F(BoneObjectiveOnCmu21, DataTermIsTheMahalanobisDistanceToTheEstimate) {
  BoneObjective::Options options;
  options.data_weight_m = 0.004;
  BoneObjective objective = *BoneObjective::Create(cmu21_, options);
  ASSERT_TRUE(objective.SetReferenceLengths(reference_m_).ok());
  std::mt19937_64 rng(7);
  std::vector<Eigen::Matrix3d> covariances;
  for (int j = 0; j < cmu21_.joint_count(); ++j) {
    covariances.push_back(testing::RandomCovariance(0.03, rng));
  }
  motion::Positions estimate = testing::AddNoise(truth_, 0.03, rng);
  // Joint 4 missing, joint 9 with a singular covariance: both left out.
  estimate.col(4).setConstant(kNaN);
  covariances[9] = Eigen::Matrix3d::Zero();
  ASSERT_TRUE(objective.SetDataTerm(estimate, covariances).ok());
  EXPECT_EQ(objective.data_joint_count(), cmu21_.joint_count() - 2);

  const motion::Positions candidate = testing::AddNoise(truth_, 0.02, rng);
  // Independent: each residual solved against P_j by LDLT (the objective
  // uses an LLT-built precision).
  double expected_data = 0.0;
  for (int j = 0; j < cmu21_.joint_count(); ++j) {
    if (j == 4 || j == 9) continue;
    const Eigen::Vector3d r = candidate.col(j) - estimate.col(j);
    expected_data += r.dot(covariances[j].ldlt().solve(r));
  }
  const Eigen::VectorXd x = testing::Stack(candidate);
  EXPECT_NEAR(objective.DataTerm(x), expected_data, 1e-9 * expected_data);
  // §3.1 S' = S + μ · data term.
  EXPECT_NEAR(objective(x), objective.BoneDeviation(x) + 0.004 * expected_data, 1e-9);
  objective.ClearDataTerm();
  EXPECT_EQ(objective.data_joint_count(), 0);
  EXPECT_DOUBLE_EQ(objective(x), objective.BoneDeviation(x));
}

TEST(BoneObjective, RejectsBadInput) {
  const skeleton::Skeleton lower6 = *skeleton::BuiltIn("lower6");
  BoneObjective::Options options;
  options.data_weight_m = -1.0;
  EXPECT_THAT(BoneObjective::Create(lower6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("data_weight_m")));
  BoneObjective objective = *BoneObjective::Create(lower6, {});
  EXPECT_THAT(objective.SetReferenceLengths(Eigen::VectorXd::Ones(4)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("5")));
  Eigen::VectorXd reference = Eigen::VectorXd::Ones(5);
  reference[2] = -0.1;
  EXPECT_THAT(objective.SetReferenceLengths(reference),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bone 2")));
  EXPECT_TRUE(std::isnan(objective.reference_lengths_m()[2]));  // unchanged
  const std::vector<Eigen::Matrix3d> covariances(5, Eigen::Matrix3d::Identity());
  EXPECT_THAT(objective.SetDataTerm(motion::Positions::Zero(3, 6), covariances),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("covariances")));
}

}  // namespace
}  // namespace mocap::optimise
