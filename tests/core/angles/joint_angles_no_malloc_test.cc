// JointAngles::Compute allocates nothing. This binary compiles
// core/angles/joint_angles.cc itself with EIGEN_RUNTIME_NO_MALLOC and NDEBUG
// off (tests/core/angles/CMakeLists.txt), so an Eigen heap allocation while
// set_is_malloc_allowed(false) aborts; a death test shows that it does.
#include <cmath>
#include <cstdlib>

#include "Eigen/Core"
#include "core/angles/joint_angles.h"
#include "core/skeleton/builtin.h"
#include "gtest/gtest.h"

#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "this test needs EIGEN_RUNTIME_NO_MALLOC"
#endif
#ifdef NDEBUG
#error "this test needs NDEBUG off: Eigen's malloc check is an eigen_assert"
#endif

namespace mocap::angles {
namespace {

TEST(JointAnglesNoMallocDeathTest, EigenAllocationInAGuardedRegionAborts) {
  EXPECT_DEATH(
      {
        Eigen::internal::set_is_malloc_allowed(false);
        Eigen::VectorXd v = Eigen::VectorXd::Ones(100);
        std::exit(v.sum() > 0 ? 0 : 1);
      },
      "heap allocation is forbidden");
}

TEST(JointAnglesNoMalloc, ComputeAllocatesNothing) {
  for (const char* name : {"cmu21", "lower6", "kinect_v2", "azure_kinect"}) {
    const skeleton::Skeleton skeleton = *skeleton::BuiltIn(name);
    const JointAngles angles = *JointAngles::Create(skeleton, {});
    // Any pose with distinct joints: a helix.
    motion::Positions pose(3, skeleton.joint_count());
    for (int j = 0; j < skeleton.joint_count(); ++j) {
      pose.col(j) << 0.2 * std::cos(j), 1.8 - 0.08 * j, 0.2 * std::sin(j);
    }
    Eigen::VectorXd out(angles.angle_count());
    Eigen::internal::set_is_malloc_allowed(false);
    angles.Compute(pose, out);
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_TRUE(out.allFinite()) << name;
  }
}

}  // namespace
}  // namespace mocap::angles
