#include "core/pipeline/joint_placement.h"

#include <cmath>
#include <limits>

#include "core/skeleton/skeleton.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::pipeline {
namespace {

using ::mocap::testing::MatricesNear;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// root 0 — 1 — 2 — 3 (a chain) and 0 — 4 (a second branch).
skeleton::Skeleton Chain() {
  return *skeleton::Skeleton::Create("chain", {"Root", "A", "B", "C", "D"}, {-1, 0, 1, 2, 0});
}

TEST(JointPlacement, LeavesAKnownPoseAlone) {
  motion::Positions pose = motion::Positions::Random(3, 5);
  const motion::Positions before = pose;
  JointPlacement placement(Chain());
  EXPECT_EQ(placement.Place(Eigen::VectorXd::Ones(4), pose), 0);
  EXPECT_TRUE(MatricesNear(pose, before, 0.0));
}

TEST(JointPlacement, ContinuesALeafAlongItsParentsBone) {
  // (J2): C unknown, B − A points along +x, bone B-C 0.3 m: C = B + 0.3 x.
  motion::Positions pose(3, 5);
  pose.col(0) << 0, 0, 0;
  pose.col(1) << 1, 0, 0;
  pose.col(2) << 2, 0, 0;
  pose.col(3).setConstant(kNaN);
  pose.col(4) << 0, 1, 0;
  const Eigen::VectorXd lengths = (Eigen::VectorXd(4) << 1, 1, 0.3, 1).finished();
  JointPlacement placement(Chain());
  EXPECT_EQ(placement.Place(lengths, pose), 1);
  EXPECT_TRUE(MatricesNear(pose.col(3), Eigen::Vector3d(2.3, 0, 0), 1e-12));
}

TEST(JointPlacement, PutsAMiddleJointTowardsItsKnownChild) {
  // (J1): B unknown between A (1,0,0) and C (1,2,0), bone A-B 0.5: B = A + 0.5 y.
  motion::Positions pose(3, 5);
  pose.col(0) << 0, 0, 0;
  pose.col(1) << 1, 0, 0;
  pose.col(2).setConstant(kNaN);
  pose.col(3) << 1, 2, 0;
  pose.col(4) << 0, 1, 0;
  const Eigen::VectorXd lengths = (Eigen::VectorXd(4) << 1, 0.5, 1, 1).finished();
  JointPlacement placement(Chain());
  placement.Place(lengths, pose);
  EXPECT_TRUE(MatricesNear(pose.col(2), Eigen::Vector3d(1, 0.5, 0), 1e-12));
}

TEST(JointPlacement, PlacesAJointAtItsParentWhileItsLengthIsUnknown) {
  // (J3) with L unknown (NaN): at the parent.
  motion::Positions pose(3, 5);
  pose.col(0) << 0, 0, 0;
  pose.col(1) << 1, 0, 0;
  pose.col(2) << 2, 0, 0;
  pose.col(3).setConstant(kNaN);
  pose.col(4) << 0, 1, 0;
  JointPlacement placement(Chain());
  placement.Place(Eigen::VectorXd::Constant(4, kNaN), pose);
  EXPECT_TRUE(MatricesNear(pose.col(3), pose.col(2), 0.0));
}

TEST(JointPlacement, PutsAnUnknownRootAmongItsChildrenAndAnEmptyPoseAtTheOrigin) {
  motion::Positions pose = motion::Positions::Constant(3, 5, kNaN);
  pose.col(1) << 1, 0, 0;
  pose.col(4) << 0, 1, 0;
  JointPlacement placement(Chain());
  placement.Place(Eigen::VectorXd::Ones(4), pose);
  EXPECT_TRUE(MatricesNear(pose.col(0), Eigen::Vector3d(0.5, 0.5, 0), 1e-12));
  EXPECT_TRUE(pose.allFinite());

  motion::Positions empty = motion::Positions::Constant(3, 5, kNaN);
  EXPECT_EQ(placement.Place(Eigen::VectorXd::Ones(4), empty), 5);
  EXPECT_TRUE(empty.allFinite());
  EXPECT_TRUE(MatricesNear(empty.col(0), Eigen::Vector3d::Zero(), 0.0));
}

}  // namespace
}  // namespace mocap::pipeline
