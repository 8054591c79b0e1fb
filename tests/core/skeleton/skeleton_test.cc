#include "core/skeleton/skeleton.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::skeleton {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(Skeleton, BuildsBonesInJointOrder) {
  absl::StatusOr<Skeleton> s = Skeleton::Create("arm", {"Shoulder", "Elbow", "Wrist"}, {-1, 0, 1});
  ASSERT_THAT(s, IsOk());
  EXPECT_EQ(s->root(), 0);
  ASSERT_EQ(s->bone_count(), 2);
  EXPECT_EQ(s->bones()[0].parent, 0);
  EXPECT_EQ(s->bones()[0].child, 1);
  EXPECT_EQ(s->bones()[1].name, "Elbow-Wrist");
  EXPECT_EQ(s->FindJoint("Wrist"), 2);
  EXPECT_EQ(s->FindJoint("Knee"), kNoJoint);
  EXPECT_THAT(s->JointIndex("Knee"), StatusIs(absl::StatusCode::kNotFound, HasSubstr("Knee")));
}

TEST(Skeleton, TopologicalOrderPutsParentsFirst) {
  // Root listed last, children before their parents.
  absl::StatusOr<Skeleton> s = Skeleton::Create("odd", {"C", "B", "A"}, {1, 2, -1});
  ASSERT_THAT(s, IsOk());
  EXPECT_THAT(s->topological_order(), ElementsAre(2, 1, 0));
}

TEST(Skeleton, RejectsEmpty) {
  EXPECT_THAT(Skeleton::Create("none", {}, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no joints")));
}

TEST(Skeleton, RejectsDuplicateNames) {
  EXPECT_THAT(Skeleton::Create("dup", {"A", "B", "A"}, {-1, 0, 1}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'A' is not unique")));
}

TEST(Skeleton, RejectsTwoRoots) {
  EXPECT_THAT(Skeleton::Create("two", {"A", "B"}, {-1, -1}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("two roots")));
}

TEST(Skeleton, RejectsNoRoot) {
  EXPECT_THAT(Skeleton::Create("loop", {"A", "B"}, {1, 0}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no root")));
}

TEST(Skeleton, RejectsCycleBesideTheRoot) {
  EXPECT_THAT(Skeleton::Create("cycle", {"R", "A", "B"}, {-1, 2, 1}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("cycle")));
}

TEST(Skeleton, RejectsParentOutOfRange) {
  EXPECT_THAT(Skeleton::Create("range", {"R", "A"}, {-1, 7}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("invalid parent 7")));
  EXPECT_THAT(Skeleton::Create("self", {"R", "A"}, {-1, 1}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("invalid parent 1")));
}

TEST(Skeleton, RejectsMismatchedParents) {
  EXPECT_THAT(Skeleton::Create("short", {"R", "A"}, {-1}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("1 parents")));
}

TEST(Skeleton, SetAnglesChecksJointIndices) {
  absl::StatusOr<Skeleton> s = Skeleton::Create("arm", {"Shoulder", "Elbow", "Wrist"}, {-1, 0, 1});
  ASSERT_THAT(s, IsOk());
  AngleDefinition angle;
  angle.name = "elbow";
  angle.proximal = 0;
  angle.middle = 1;
  angle.distal = 3;
  EXPECT_THAT(s->SetAngles({angle}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("out of range")));
  angle.distal = 2;
  EXPECT_THAT(s->SetAngles({angle}), IsOk());
  EXPECT_EQ(s->angles().size(), 1u);
}

}  // namespace
}  // namespace mocap::skeleton
