#include "core/optimise/bone_projection.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "Eigen/Cholesky"
#include "Eigen/Eigenvalues"
#include "Eigen/QR"
#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/optimise/test_poses.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::optimise {
namespace {

using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;
using Options = BoneProjection::Options;
using TerminationReason = BoneProjection::TerminationReason;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

skeleton::Skeleton TwoJoints() { return *skeleton::Skeleton::Create("pair", {"A", "B"}, {-1, 0}); }

BoneProjection MakeProjection(const skeleton::Skeleton& skeleton, const Options& options) {
  absl::StatusOr<BoneProjection> projection = BoneProjection::Create(skeleton, options);
  EXPECT_TRUE(projection.ok()) << projection.status();
  return *std::move(projection);
}

// Dense constraint Jacobian of the bones at a pose (P1), M × 3J, built here
// independently of the projection's sparse assembly.
Eigen::MatrixXd BoneJacobian(const skeleton::Skeleton& skeleton, const motion::Positions& x) {
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(skeleton.bone_count(), 3 * x.cols());
  for (int m = 0; m < skeleton.bone_count(); ++m) {
    const skeleton::Bone& bone = skeleton.bones()[m];
    const Eigen::Vector3d e = (x.col(bone.parent) - x.col(bone.child)).normalized();
    jacobian.block<1, 3>(m, 3 * bone.parent) = e.transpose();
    jacobian.block<1, 3>(m, 3 * bone.child) = -e.transpose();
  }
  return jacobian;
}

TEST(BoneProjection, OneBoneSplitsTheCorrectionInProportionToTheVariances) {
  // Two joints with P_a = σa² I, P_b = σb² I, one bone of reference L, the
  // estimate at distance d along e = (a − b)/d. Minimise
  //   ‖Δa‖²/σa² + ‖Δb‖²/σb²   s.t.   ‖(a + Δa) − (b + Δb)‖ = L.
  // Lagrange: Δa/σa² = −λ e', Δb/σb² = +λ e' with e' the final bone direction,
  // so both corrections lie along the bone, e' = e, and the new length is
  // d − (|Δa| + |Δb|) along e = L. Hence |Δa| + |Δb| = d − L and |Δa|/|Δb| = σa²/σb²:
  //   Δa = −σa²/(σa² + σb²)·(d − L)·e,   Δb = +σb²/(σa² + σb²)·(d − L)·e.
  const skeleton::Skeleton pair = TwoJoints();
  const double var_a = 0.02 * 0.02, var_b = 0.05 * 0.05, length = 0.30;
  motion::Positions estimate(3, 2);
  estimate.col(0) << 0.0, 0.0, 0.0;
  estimate.col(1) << 0.3, 0.1, -0.2;
  const Eigen::Vector3d difference = estimate.col(0) - estimate.col(1);
  const double d = difference.norm();
  const Eigen::Vector3d e = difference / d;
  const std::vector<Eigen::Matrix3d> covariances = {var_a * Eigen::Matrix3d::Identity(),
                                                    var_b * Eigen::Matrix3d::Identity()};
  motion::Positions expected = estimate;
  expected.col(0) -= var_a / (var_a + var_b) * (d - length) * e;
  expected.col(1) += var_b / (var_a + var_b) * (d - length) * e;

  Options options;
  options.compute_constrained_covariance = true;
  BoneProjection projection = MakeProjection(pair, options);
  motion::Positions projected;
  const BoneProjection::Summary summary =
      projection.Project(estimate, covariances, Eigen::VectorXd::Constant(1, length), &projected);
  EXPECT_EQ(summary.termination, TerminationReason::kConverged);
  EXPECT_EQ(summary.constrained_bones, 1);
  EXPECT_NEAR(summary.initial_violation_m, d - length, 1e-15);
  EXPECT_TRUE(MatricesNear(projected, expected, 1e-12));
  EXPECT_NEAR((projected.col(0) - projected.col(1)).norm(), length, 1e-12);

  // (P5) with J = [eᵀ, −eᵀ], P Jᵀ = [σa² e; −σb² e], J P Jᵀ = σa² + σb²:
  //   P̃_aa = σa² I − σa⁴ e eᵀ/(σa² + σb²), P̃_ab = σa² σb² e eᵀ/(σa² + σb²),
  //   P̃_bb = σb² I − σb⁴ e eᵀ/(σa² + σb²).
  const Eigen::Matrix3d eet = e * e.transpose();
  const double sum = var_a + var_b;
  Eigen::MatrixXd expected_covariance(6, 6);
  expected_covariance << var_a * Eigen::Matrix3d::Identity() - var_a * var_a / sum * eet,
      var_a * var_b / sum * eet, var_a * var_b / sum * eet,
      var_b * Eigen::Matrix3d::Identity() - var_b * var_b / sum * eet;
  EXPECT_TRUE(MatricesNear(projection.constrained_covariance(), expected_covariance, 1e-15));
  EXPECT_TRUE(MatricesNear(projection.ConstrainedJointCovariance(1),
                           expected_covariance.block<3, 3>(3, 3), 1e-15));
}

TEST(BoneProjection, EqualWeightingSplitsTheCorrectionInHalf) {
  // W = I is the σa = σb case of the closed form above: each joint moves
  // (d − L)/2 along the bone. No covariances needed.
  const skeleton::Skeleton pair = TwoJoints();
  motion::Positions estimate(3, 2);
  estimate.col(0) << 0.1, 1.0, 0.0;
  estimate.col(1) << 0.1, 0.5, 0.2;
  const Eigen::Vector3d difference = estimate.col(0) - estimate.col(1);
  const double d = difference.norm();
  const double length = 0.6;  // stretch this time
  motion::Positions expected = estimate;
  expected.col(0) -= 0.5 * (d - length) * difference / d;
  expected.col(1) += 0.5 * (d - length) * difference / d;
  Options options;
  options.weighting = BoneProjection::Weighting::kEqual;
  BoneProjection projection = MakeProjection(pair, options);
  motion::Positions projected;
  const auto summary =
      projection.Project(estimate, {}, Eigen::VectorXd::Constant(1, length), &projected);
  EXPECT_EQ(summary.termination, TerminationReason::kConverged);
  EXPECT_TRUE(MatricesNear(projected, expected, 1e-12));
}

TEST(BoneProjection, LeavesAValidPoseUnchanged) {
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  const motion::Positions truth = testing::StrideCmu21(cmu21);
  std::mt19937_64 rng(9);
  std::vector<Eigen::Matrix3d> covariances;
  for (int j = 0; j < cmu21.joint_count(); ++j) {
    covariances.push_back(testing::RandomCovariance(0.03, rng));
  }
  BoneProjection projection = MakeProjection(cmu21, {});
  motion::Positions projected;
  const auto summary =
      projection.Project(truth, covariances, motion::BoneLengths(cmu21, truth), &projected);
  EXPECT_EQ(summary.termination, TerminationReason::kConverged);
  EXPECT_EQ(summary.iterations, 0);
  EXPECT_TRUE(MatricesNear(projected, truth, 0.0));
}

// The invariants of a covariance-weighted projection of a noisy cmu21 pose,
// over seeded trials: bone lengths restored to 1e-6 m; first-order
// optimality (KKT: W (x − x̂) = −Jᵀλ, i.e. W (x − x̂) in the row space of J);
// no larger Mahalanobis cost than the true pose, which is also feasible; and
// P̃ symmetric, positive semi-definite, with zero variance along the
// constraints (J P̃ = 0).
TEST(BoneProjection, RestoresBoneLengthsOptimallyOverSeededTrials) {
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  const motion::Positions truth = testing::StrideCmu21(cmu21);
  const Eigen::VectorXd reference = motion::BoneLengths(cmu21, truth);
  Options options;
  options.compute_constrained_covariance = true;
  BoneProjection projection = MakeProjection(cmu21, options);
  const int dimension = 3 * cmu21.joint_count();
  for (int trial = 0; trial < 20; ++trial) {
    std::mt19937_64 rng(1000 + trial);
    std::vector<Eigen::Matrix3d> covariances;
    Eigen::MatrixXd weight = Eigen::MatrixXd::Zero(dimension, dimension);  // W = blockdiag(P⁻¹)
    for (int j = 0; j < cmu21.joint_count(); ++j) {
      covariances.push_back(testing::RandomCovariance(0.03, rng));
      weight.block<3, 3>(3 * j, 3 * j) = covariances[j].ldlt().solve(Eigen::Matrix3d::Identity());
    }
    const motion::Positions estimate = testing::AddNoise(truth, 0.03, rng);
    motion::Positions projected;
    const auto summary = projection.Project(estimate, covariances, reference, &projected);
    ASSERT_EQ(summary.termination, TerminationReason::kConverged) << "trial " << trial;
    EXPECT_LE(summary.iterations, 25);
    EXPECT_LT(summary.final_violation_m, 1e-6);
    EXPECT_TRUE(MatricesNear(motion::BoneLengths(cmu21, projected), reference, 1e-6));

    const Eigen::VectorXd step = testing::Stack(projected) - testing::Stack(estimate);
    const Eigen::VectorXd gradient = weight * step;
    const Eigen::MatrixXd jacobian = BoneJacobian(cmu21, projected);
    const Eigen::VectorXd lambda =
        jacobian.transpose().colPivHouseholderQr().solve(gradient);  // least squares
    EXPECT_LT((jacobian.transpose() * lambda - gradient).norm(), 1e-6 * gradient.norm())
        << "trial " << trial;
    const Eigen::VectorXd to_truth = testing::Stack(truth) - testing::Stack(estimate);
    EXPECT_LE(step.dot(weight * step), to_truth.dot(weight * to_truth));

    const Eigen::MatrixXd& constrained = projection.constrained_covariance();
    EXPECT_TRUE(MatricesNear(constrained, constrained.transpose(), 1e-15));
    EXPECT_TRUE(MatricesNear(jacobian * constrained,
                             Eigen::MatrixXd::Zero(cmu21.bone_count(), dimension), 1e-10));
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(constrained);
    EXPECT_GT(eigen.eigenvalues().minCoeff(), -1e-12);
  }
}

TEST(BoneProjection, SolvesOnEveryBuiltInTree) {
  // The sparse Cholesky factors follow each skeleton's tree (elimination
  // deepest first): on every built-in skeleton, random poses (uniform in a
  // 1 m cube, so bones of any direction and length) with 3 cm noise, the SQP
  // must reach a KKT point (W Δ in the row space of J, checked by dense QR
  // here), the constrained covariance must satisfy J P̃ = 0, and the fast path
  // of `default` (fast_restoration) must reach the lengths too.
  for (const std::string& name : skeleton::BuiltInNames()) {
    const skeleton::Skeleton skeleton = *skeleton::BuiltIn(name);
    const int joints = skeleton.joint_count();
    Options exact;
    exact.compute_constrained_covariance = true;
    Options fast;
    fast.fast_restoration = true;
    fast.tolerance_m = 1e-8;
    BoneProjection sqp = MakeProjection(skeleton, exact);
    BoneProjection fast_path = MakeProjection(skeleton, fast);
    for (int trial = 0; trial < 5; ++trial) {
      std::mt19937_64 rng(2000 + trial);
      std::uniform_real_distribution<double> cube(-0.5, 0.5);
      motion::Positions truth(3, joints);
      for (int j = 0; j < joints; ++j) truth.col(j) << cube(rng), cube(rng), cube(rng);
      const Eigen::VectorXd reference = motion::BoneLengths(skeleton, truth);
      std::vector<Eigen::Matrix3d> covariances;
      Eigen::MatrixXd weight = Eigen::MatrixXd::Zero(3 * joints, 3 * joints);
      for (int j = 0; j < joints; ++j) {
        covariances.push_back(testing::RandomCovariance(0.03, rng));
        weight.block<3, 3>(3 * j, 3 * j) = covariances[j].ldlt().solve(Eigen::Matrix3d::Identity());
      }
      const motion::Positions estimate = testing::AddNoise(truth, 0.03, rng);
      motion::Positions projected;
      const auto summary = sqp.Project(estimate, covariances, reference, &projected);
      ASSERT_EQ(summary.termination, TerminationReason::kConverged) << name << " " << trial;
      EXPECT_TRUE(MatricesNear(motion::BoneLengths(skeleton, projected), reference, 1e-6));
      const Eigen::VectorXd gradient =
          weight * (testing::Stack(projected) - testing::Stack(estimate));
      const Eigen::MatrixXd jacobian = BoneJacobian(skeleton, projected);
      const Eigen::VectorXd lambda = jacobian.transpose().colPivHouseholderQr().solve(gradient);
      // 1e-4, not the 1e-6 of cmu21's stride above: on these random poses
      // W + Σ λ ∇²c is often indefinite and the SQP falls back to Gauss–Newton
      // steps (measured: as it did with the dense LDLT before), which converge
      // linearly and stop once a step is under tolerance_m.
      EXPECT_LT((jacobian.transpose() * lambda - gradient).norm(), 1e-4 * gradient.norm())
          << name << " " << trial;
      EXPECT_TRUE(MatricesNear(jacobian * sqp.constrained_covariance(),
                               Eigen::MatrixXd::Zero(skeleton.bone_count(), 3 * joints), 1e-10))
          << name << " " << trial;

      motion::Positions restored;
      const auto fast_summary = fast_path.Project(estimate, covariances, reference, &restored);
      EXPECT_EQ(fast_summary.termination, TerminationReason::kFeasible) << name << " " << trial;
      EXPECT_TRUE(MatricesNear(motion::BoneLengths(skeleton, restored), reference, 1e-7))
          << name << " " << trial;
    }
  }
}

TEST(BoneProjection, SkipsBonesWithoutAReferenceOrWithAMissingJoint) {
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  const motion::Positions truth = testing::StrideCmu21(cmu21);
  std::mt19937_64 rng(13);
  motion::Positions estimate = testing::AddNoise(truth, 0.03, rng);
  const std::vector<Eigen::Matrix3d> covariances(cmu21.joint_count(),
                                                 0.03 * 0.03 * Eigen::Matrix3d::Identity());
  Eigen::VectorXd reference = motion::BoneLengths(cmu21, truth);
  reference[3] = kNaN;  // one bone unconstrained
  const int missing = cmu21.FindJoint("LeftHand");
  estimate.col(missing).setConstant(kNaN);  // a missing joint: its two bones drop out
  BoneProjection projection = MakeProjection(cmu21, {});
  motion::Positions projected;
  const auto summary = projection.Project(estimate, covariances, reference, &projected);
  EXPECT_EQ(summary.termination, TerminationReason::kConverged);
  EXPECT_EQ(summary.constrained_bones, cmu21.bone_count() - 3);
  EXPECT_TRUE(projected.col(missing).array().isNaN().all());
  const Eigen::VectorXd lengths = motion::BoneLengths(cmu21, projected);
  int checked = 0;
  for (int m = 0; m < cmu21.bone_count(); ++m) {
    const skeleton::Bone& bone = cmu21.bones()[m];
    if (m == 3 || bone.parent == missing || bone.child == missing) continue;
    EXPECT_NEAR(lengths[m], reference[m], 1e-6) << cmu21.bones()[m].name;
    ++checked;
  }
  EXPECT_EQ(checked, cmu21.bone_count() - 3);
  // Bone 3 ends at LeftToeBase, which no constrained bone touches: it stays
  // exactly where the estimate put it.
  const int toe = cmu21.bones()[3].child;
  EXPECT_EQ(cmu21.joint_names()[toe], "LeftToeBase");
  EXPECT_TRUE(MatricesNear(projected.col(toe), estimate.col(toe), 0.0));

  // No usable bone at all: the estimate comes back as it was.
  const Eigen::VectorXd none = Eigen::VectorXd::Constant(cmu21.bone_count(), kNaN);
  const auto untouched = projection.Project(estimate, covariances, none, &projected);
  EXPECT_EQ(untouched.termination, TerminationReason::kNoConstraints);
  EXPECT_EQ(untouched.iterations, 0);
  EXPECT_TRUE(projected.col(missing).array().isNaN().all());
  motion::Positions expected = estimate;
  expected.col(missing).setZero();  // NaN ≠ NaN: compare the rest
  projected.col(missing).setZero();
  EXPECT_TRUE(MatricesNear(projected, expected, 0.0));
}

TEST(BoneProjection, ProjectsInPlace) {
  const skeleton::Skeleton lower6 = *skeleton::BuiltIn("lower6");
  const motion::Positions truth = testing::StepLower6(lower6);
  std::mt19937_64 rng(17);
  motion::Positions pose = testing::AddNoise(truth, 0.03, rng);
  const std::vector<Eigen::Matrix3d> covariances(6, 1e-3 * Eigen::Matrix3d::Identity());
  BoneProjection projection = MakeProjection(lower6, {});
  motion::Positions separate;
  projection.Project(pose, covariances, motion::BoneLengths(lower6, truth), &separate);
  projection.Project(pose, covariances, motion::BoneLengths(lower6, truth), &pose);
  EXPECT_TRUE(MatricesNear(pose, separate, 0.0));
}

TEST(BoneProjection, ReportsTheIterationCap) {
  // One step on a far-off cmu21 pose cannot converge to 1e-9 m: the first
  // step is Gauss–Newton and convergence needs a step below tolerance after it.
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  const motion::Positions truth = testing::StrideCmu21(cmu21);
  std::mt19937_64 rng(19);
  const motion::Positions estimate = testing::AddNoise(truth, 0.08, rng);
  Options options;
  options.max_iterations = 1;
  options.fast_iterations = 0;  // the SQP alone
  options.tolerance_m = 1e-9;
  BoneProjection projection = MakeProjection(cmu21, options);
  motion::Positions projected;
  const auto summary = projection.Project(
      estimate, std::vector<Eigen::Matrix3d>(21, 1e-3 * Eigen::Matrix3d::Identity()),
      motion::BoneLengths(cmu21, truth), &projected);
  EXPECT_EQ(summary.termination, TerminationReason::kMaxIterations);
  EXPECT_EQ(summary.iterations, 1);
  EXPECT_LT(summary.final_violation_m, summary.initial_violation_m);
  EXPECT_GE(summary.final_violation_m, 1e-9);
}

TEST(BoneProjection, CreateRejectsBadOptions) {
  const skeleton::Skeleton lower6 = *skeleton::BuiltIn("lower6");
  Options options;
  options.tolerance_m = 0.0;
  EXPECT_THAT(BoneProjection::Create(lower6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("tolerance_m")));
  options = {};
  options.max_iterations = 0;
  EXPECT_THAT(BoneProjection::Create(lower6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("max_iterations")));
  options = {};
  options.weighting = BoneProjection::Weighting::kEqual;
  options.compute_constrained_covariance = true;
  EXPECT_THAT(BoneProjection::Create(lower6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("kCovariance")));
}

}  // namespace
}  // namespace mocap::optimise
