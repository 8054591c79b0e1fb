#include "core/skeleton/builtin.h"

#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::skeleton {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

// Parent of a joint by names, for checking the tables against design.md.
std::string ParentName(const Skeleton& s, const std::string& joint) {
  const int j = s.FindJoint(joint);
  EXPECT_NE(j, kNoJoint) << joint;
  if (j == kNoJoint || s.parents()[j] == kNoParent) return "";
  return s.joint_names()[s.parents()[j]];
}

TEST(BuiltIn, Cmu21MatchesTheDesignList) {
  absl::StatusOr<Skeleton> s = BuiltIn("cmu21");
  ASSERT_THAT(s, IsOk());
  EXPECT_EQ(s->joint_count(), 21);
  EXPECT_EQ(s->bone_count(), 20);
  EXPECT_EQ(s->joint_names()[s->root()], "Hips");
  // design.md "Skeletons": legs and Spine -> Hips, Spine1 -> Spine, Neck1 -> Spine1,
  // Head -> Neck1, both Arms -> Spine1, then down each limb.
  EXPECT_EQ(ParentName(*s, "LeftUpLeg"), "Hips");
  EXPECT_EQ(ParentName(*s, "RightUpLeg"), "Hips");
  EXPECT_EQ(ParentName(*s, "Spine"), "Hips");
  EXPECT_EQ(ParentName(*s, "Spine1"), "Spine");
  EXPECT_EQ(ParentName(*s, "Neck1"), "Spine1");
  EXPECT_EQ(ParentName(*s, "Head"), "Neck1");
  EXPECT_EQ(ParentName(*s, "LeftArm"), "Spine1");
  EXPECT_EQ(ParentName(*s, "RightArm"), "Spine1");
  EXPECT_EQ(ParentName(*s, "LeftToeBase"), "LeftFoot");
  EXPECT_EQ(ParentName(*s, "RightHandIndex1"), "RightHand");
}

TEST(BuiltIn, Lower6IsTheOsuSet) {
  absl::StatusOr<Skeleton> s = BuiltIn("lower6");
  ASSERT_THAT(s, IsOk());
  EXPECT_EQ(s->joint_count(), 6);
  // Pelvis width, two thighs, two shanks.
  ASSERT_EQ(s->bone_count(), 5);
  EXPECT_EQ(ParentName(*s, "RightHip"), "LeftHip");
  EXPECT_EQ(ParentName(*s, "LeftAnkle"), "LeftKnee");
  EXPECT_EQ(ParentName(*s, "RightKnee"), "RightHip");
  EXPECT_EQ(s->angles().size(), 6u);
}

TEST(BuiltIn, SensorSkeletonsHaveTheirSdkJointCounts) {
  absl::StatusOr<Skeleton> kinect = BuiltIn("kinect_v2");
  ASSERT_THAT(kinect, IsOk());
  EXPECT_EQ(kinect->joint_count(), 25);
  EXPECT_EQ(kinect->joint_names()[0], "SpineBase");
  EXPECT_EQ(kinect->joint_names()[24], "ThumbRight");
  EXPECT_EQ(ParentName(*kinect, "Neck"), "SpineShoulder");
  absl::StatusOr<Skeleton> azure = BuiltIn("azure_kinect");
  ASSERT_THAT(azure, IsOk());
  EXPECT_EQ(azure->joint_count(), 32);
  EXPECT_EQ(azure->joint_names()[26], "HEAD");
  EXPECT_EQ(ParentName(*azure, "EAR_RIGHT"), "HEAD");
  EXPECT_EQ(ParentName(*azure, "SHOULDER_LEFT"), "CLAVICLE_LEFT");
}

TEST(BuiltIn, EveryFullBodySkeletonHasLowerLimbElbowAndTrunkAngles) {
  for (const char* name : {"cmu21", "kinect_v2", "azure_kinect"}) {
    absl::StatusOr<Skeleton> s = BuiltIn(name);
    ASSERT_THAT(s, IsOk());
    ASSERT_EQ(s->angles().size(), 10u) << name;
    EXPECT_EQ(s->angles()[0].name, "left_hip_flexion");
    EXPECT_EQ(s->angles()[5].name, "right_knee_flexion");
    for (const AngleDefinition& angle : s->angles()) {
      EXPECT_NE(angle.proximal, kNoJoint) << name << " " << angle.name;
      EXPECT_NE(angle.distal, kNoJoint) << name << " " << angle.name;
      const bool three_point =
          angle.kind == AngleKind::kKneeFlexion || angle.kind == AngleKind::kElbowFlexion;
      EXPECT_EQ(angle.middle != kNoJoint, three_point) << name << " " << angle.name;
    }
  }
}

TEST(BuiltIn, UnknownNameListsTheKnownOnes) {
  EXPECT_THAT(BuiltIn("nuitrack9"),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("cmu21, lower6, kinect_v2")));
}

TEST(BuiltInMap, KinectToLower6PicksHipsKneesAnkles) {
  absl::StatusOr<JointMap> map = BuiltInMap("kinect_v2", "lower6");
  ASSERT_THAT(map, IsOk());
  // kinect_v2 JointType: HipLeft 12, KneeLeft 13, AnkleLeft 14, HipRight 16, ...
  EXPECT_EQ(map->source_joint, (std::vector<int>{12, 13, 14, 16, 17, 18}));
}

TEST(BuiltInMap, EveryCmu21JointHasAKinectAndAzureCounterpart) {
  for (const char* source : {"kinect_v2", "azure_kinect"}) {
    absl::StatusOr<JointMap> map = BuiltInMap(source, "cmu21");
    ASSERT_THAT(map, IsOk());
    ASSERT_EQ(map->source_joint.size(), 21u);
    for (int s : map->source_joint) EXPECT_NE(s, kNoJoint) << source;
  }
}

TEST(BuiltInMap, UnknownPairIsNotFound) {
  EXPECT_THAT(BuiltInMap("lower6", "kinect_v2"),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("lower6")));
}

}  // namespace
}  // namespace mocap::skeleton
