#include "core/angles/joint_angles.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "Eigen/Geometry"
#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::angles {
namespace {

using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;
constexpr double kThighM = 0.45;
constexpr double kShankM = 0.42;

double Radians(double degrees) { return degrees * kPi / 180.0; }
double Degrees(double radians) { return radians * 180.0 / kPi; }

// Rotations about the recording's axes (x anterior, y up, z right).
Eigen::Matrix3d RotationX(double degrees) {
  return Eigen::AngleAxisd(Radians(degrees), Eigen::Vector3d::UnitX()).toRotationMatrix();
}
Eigen::Matrix3d RotationZ(double degrees) {
  return Eigen::AngleAxisd(Radians(degrees), Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

int AngleIndex(const JointAngles& angles, const std::string& name) {
  for (int i = 0; i < angles.angle_count(); ++i) {
    if (angles.definitions()[i].name == name) return i;
  }
  ADD_FAILURE() << "no angle " << name;
  return 0;
}

int JointIndex(const skeleton::Skeleton& s, const std::string& name) {
  const int joint = s.FindJoint(name);
  EXPECT_NE(joint, skeleton::kNoJoint) << name;
  return joint;
}

// Places a leg by the joint-coordinate-system sequence that defines the
// angles: from the neutral leg (thigh and shank straight down), flex the knee
// by knee_deg about the knee's medio-lateral axis (the ankle goes posterior,
// −x, for + flexion), then abduct the hip by abduction_deg about the floating
// anterior axis (the knee goes away from the midline: +z on the right, −z on
// the left), then flex the hip by flexion_deg about the pelvis z axis (the
// knee goes anterior, +x). This is the independent construction the tests
// compare against.
void PlaceLeg(motion::Positions& pose, int hip, int knee, int ankle, skeleton::Side side,
              double flexion_deg, double abduction_deg, double knee_deg) {
  const double away = side == skeleton::Side::kRight ? -1.0 : 1.0;  // R_x sign that moves away
  const Eigen::Matrix3d hip_rotation = RotationZ(flexion_deg) * RotationX(away * abduction_deg);
  const Eigen::Vector3d down(0.0, -1.0, 0.0);
  pose.col(knee) = pose.col(hip) + hip_rotation * (kThighM * down);
  pose.col(ankle) = pose.col(knee) + hip_rotation * RotationZ(-knee_deg) * (kShankM * down);
}

// lower6 standing: hips 0.2 m apart at 0.95 m height, legs straight down.
motion::Positions StandingLower6(const skeleton::Skeleton& s) {
  motion::Positions pose = motion::Positions::Zero(3, s.joint_count());
  pose.col(JointIndex(s, "LeftHip")) << 0.3, 0.95, -0.1;
  pose.col(JointIndex(s, "RightHip")) << 0.3, 0.95, 0.1;
  PlaceLeg(pose, JointIndex(s, "LeftHip"), JointIndex(s, "LeftKnee"), JointIndex(s, "LeftAnkle"),
           skeleton::Side::kLeft, 0, 0, 0);
  PlaceLeg(pose, JointIndex(s, "RightHip"), JointIndex(s, "RightKnee"), JointIndex(s, "RightAnkle"),
           skeleton::Side::kRight, 0, 0, 0);
  return pose;
}

struct LegAngles {
  double flexion_deg = 0, abduction_deg = 0, knee_deg = 0;
};

// cmu21 with the trunk (Hips → Neck1) leaning by the trunk sequence: lateral
// lean lateral_deg about the anterior axis (top to the right, +z), then
// forward lean flexion_deg about the pelvis z axis (top anterior, +x); arms
// hanging with the elbows bent by elbow_deg.
motion::Positions Cmu21Pose(const skeleton::Skeleton& s, LegAngles left, LegAngles right,
                            double trunk_flexion_deg, double trunk_lateral_deg,
                            double elbow_left_deg, double elbow_right_deg) {
  motion::Positions pose = motion::Positions::Zero(3, s.joint_count());
  auto at = [&](const char* name) { return pose.col(JointIndex(s, name)); };
  at("Hips") << 0.0, 1.0, 0.0;
  at("LeftUpLeg") << 0.0, 0.95, -0.09;
  at("RightUpLeg") << 0.0, 0.95, 0.09;
  PlaceLeg(pose, JointIndex(s, "LeftUpLeg"), JointIndex(s, "LeftLeg"), JointIndex(s, "LeftFoot"),
           skeleton::Side::kLeft, left.flexion_deg, left.abduction_deg, left.knee_deg);
  PlaceLeg(pose, JointIndex(s, "RightUpLeg"), JointIndex(s, "RightLeg"), JointIndex(s, "RightFoot"),
           skeleton::Side::kRight, right.flexion_deg, right.abduction_deg, right.knee_deg);
  at("LeftToeBase") = at("LeftFoot") + Eigen::Vector3d(0.15, -0.05, 0.0);
  at("RightToeBase") = at("RightFoot") + Eigen::Vector3d(0.15, -0.05, 0.0);
  const Eigen::Matrix3d trunk = RotationZ(-trunk_flexion_deg) * RotationX(trunk_lateral_deg);
  const Eigen::Vector3d hips = at("Hips");
  auto trunk_point = [&](double height_m, double lateral_m) -> Eigen::Vector3d {
    return hips + trunk * Eigen::Vector3d(0.0, height_m, lateral_m);
  };
  at("Spine") = trunk_point(0.15, 0.0);
  at("Spine1") = trunk_point(0.35, 0.0);
  at("Neck1") = trunk_point(0.55, 0.0);
  at("Head") = trunk_point(0.70, 0.0);
  at("LeftArm") = trunk_point(0.50, -0.18);
  at("RightArm") = trunk_point(0.50, 0.18);
  const Eigen::Vector3d down(0.0, -1.0, 0.0);
  for (const auto& [side, elbow_deg] : {std::pair{std::string("Left"), elbow_left_deg},
                                        std::pair{std::string("Right"), elbow_right_deg}}) {
    at((side + "ForeArm").c_str()) = at((side + "Arm").c_str()) + 0.3 * down;
    // Forearm forward (+x) by the elbow angle.
    at((side + "Hand").c_str()) =
        at((side + "ForeArm").c_str()) + 0.25 * (RotationZ(elbow_deg) * down);
    at((side + "HandIndex1").c_str()) = at((side + "Hand").c_str()) + 0.08 * down;
  }
  return pose;
}

class Lower6Angles : public ::testing::Test {
 protected:
  skeleton::Skeleton lower6_ = *skeleton::BuiltIn("lower6");
  JointAngles angles_ = *JointAngles::Create(lower6_, {});
  Eigen::VectorXd Compute(const motion::Positions& pose) const {
    Eigen::VectorXd out(angles_.angle_count());
    angles_.Compute(pose, out);
    return out;
  }
  double Angle(const motion::Positions& pose, const std::string& name) const {
    return Compute(pose)[AngleIndex(angles_, name)];
  }
};

TEST_F(Lower6Angles, StandingStraightIsZeroEverywhere) {
  ASSERT_EQ(angles_.angle_count(), 6);
  EXPECT_TRUE(::mocap::testing::MatricesNear(Compute(StandingLower6(lower6_)),
                                             Eigen::VectorXd::Zero(6), 1e-9));
}

TEST_F(Lower6Angles, HipFlexionAndAbductionReadBackTheJointCoordinateSequence) {
  // 45° abduction at 60° flexion, built by rotating the thigh explicitly
  // (PlaceLeg); (A5), (A6) must return the rotation angles themselves.
  for (skeleton::Side side : {skeleton::Side::kLeft, skeleton::Side::kRight}) {
    const std::string prefix = side == skeleton::Side::kLeft ? "Left" : "Right";
    const std::string name = side == skeleton::Side::kLeft ? "left" : "right";
    motion::Positions pose = StandingLower6(lower6_);
    PlaceLeg(pose, JointIndex(lower6_, prefix + "Hip"), JointIndex(lower6_, prefix + "Knee"),
             JointIndex(lower6_, prefix + "Ankle"), side, 60.0, 45.0, 0.0);
    EXPECT_NEAR(Angle(pose, name + "_hip_flexion"), 60.0, 1e-9) << name;
    EXPECT_NEAR(Angle(pose, name + "_hip_abduction"), 45.0, 1e-9) << name;
    EXPECT_NEAR(Angle(pose, name + "_knee_flexion"), 0.0, 1e-5) << name;
  }
}

TEST_F(Lower6Angles, ExtensionAndAdductionAreNegative) {
  motion::Positions pose = StandingLower6(lower6_);
  PlaceLeg(pose, JointIndex(lower6_, "RightHip"), JointIndex(lower6_, "RightKnee"),
           JointIndex(lower6_, "RightAnkle"), skeleton::Side::kRight, -15.0, -8.0, 0.0);
  EXPECT_NEAR(Angle(pose, "right_hip_flexion"), -15.0, 1e-9);
  EXPECT_NEAR(Angle(pose, "right_hip_abduction"), -8.0, 1e-9);
}

TEST_F(Lower6Angles, FrontalProjectionAgreesWithJcsOnlyWithoutFlexion) {
  JointAngles::Options options;
  options.abduction = AbductionConvention::kFrontalProjection;
  const JointAngles frontal = *JointAngles::Create(lower6_, options);
  const int right_abduction = AngleIndex(frontal, "right_hip_abduction");
  const int left_abduction = AngleIndex(frontal, "left_hip_abduction");
  // d = (cos a sin f, −cos a cos f, ±sin a) from the JCS sequence, so the
  // frontal angle atan2(sin a, cos a cos f) = atan(tan a / cos f).
  for (const auto& [flexion_deg, abduction_deg] :
       {std::pair{0.0, 20.0}, std::pair{60.0, 45.0}, std::pair{60.0, -10.0}}) {
    motion::Positions pose = StandingLower6(lower6_);
    PlaceLeg(pose, JointIndex(lower6_, "RightHip"), JointIndex(lower6_, "RightKnee"),
             JointIndex(lower6_, "RightAnkle"), skeleton::Side::kRight, flexion_deg, abduction_deg,
             0.0);
    PlaceLeg(pose, JointIndex(lower6_, "LeftHip"), JointIndex(lower6_, "LeftKnee"),
             JointIndex(lower6_, "LeftAnkle"), skeleton::Side::kLeft, flexion_deg, abduction_deg,
             0.0);
    const double expected =
        Degrees(std::atan(std::tan(Radians(abduction_deg)) / std::cos(Radians(flexion_deg))));
    EXPECT_NEAR(frontal.AngleDeg(right_abduction, pose), expected, 1e-9);
    EXPECT_NEAR(frontal.AngleDeg(left_abduction, pose), expected, 1e-9);
  }
  // algorithms.md §5.2 quotes the check: 60° flexion, −10° JCS → −19.4° frontal.
  motion::Positions pose = StandingLower6(lower6_);
  PlaceLeg(pose, JointIndex(lower6_, "RightHip"), JointIndex(lower6_, "RightKnee"),
           JointIndex(lower6_, "RightAnkle"), skeleton::Side::kRight, 60.0, -10.0, 0.0);
  EXPECT_NEAR(frontal.AngleDeg(right_abduction, pose), -19.4, 0.05);
  EXPECT_NEAR(Angle(pose, "right_hip_abduction"), -10.0, 1e-9);
}

TEST_F(Lower6Angles, KneeFlexionIsSignedAndIndependentOfHipPosture) {
  struct Case {
    double hip_flexion_deg, hip_abduction_deg, knee_deg;
  };
  // 90° bent; −10° hyperextension; 45° in a flexed, abducted thigh, where
  // algorithms.md §5.2 notes that the atan2 form would give 43.2°.
  for (const Case& c : {Case{0, 0, 90}, Case{0, 0, -10}, Case{30, 45, 45}, Case{-20, 10, 120}}) {
    for (skeleton::Side side : {skeleton::Side::kLeft, skeleton::Side::kRight}) {
      const std::string prefix = side == skeleton::Side::kLeft ? "Left" : "Right";
      const std::string name = side == skeleton::Side::kLeft ? "left" : "right";
      motion::Positions pose = StandingLower6(lower6_);
      PlaceLeg(pose, JointIndex(lower6_, prefix + "Hip"), JointIndex(lower6_, prefix + "Knee"),
               JointIndex(lower6_, prefix + "Ankle"), side, c.hip_flexion_deg, c.hip_abduction_deg,
               c.knee_deg);
      EXPECT_NEAR(Angle(pose, name + "_knee_flexion"), c.knee_deg, 1e-9)
          << name << " hip " << c.hip_flexion_deg << "/" << c.hip_abduction_deg;
      EXPECT_NEAR(Angle(pose, name + "_hip_flexion"), c.hip_flexion_deg, 1e-9);
    }
  }
}

TEST_F(Lower6Angles, YawAndTranslationOfTheWholeBodyChangeNothing) {
  // Without a spine joint the pelvis frame is built from the hips and the
  // global up, so a turn about the vertical plus a shift leaves every angle.
  motion::Positions pose = StandingLower6(lower6_);
  PlaceLeg(pose, 0, 1, 2, skeleton::Side::kLeft, 25.0, 10.0, 40.0);
  PlaceLeg(pose, 3, 4, 5, skeleton::Side::kRight, -10.0, 5.0, 5.0);
  const Eigen::Matrix3d yaw =
      Eigen::AngleAxisd(Radians(130.0), Eigen::Vector3d::UnitY()).toRotationMatrix();
  const motion::Positions moved = (yaw * pose).colwise() + Eigen::Vector3d(2.0, 0.1, -3.0);
  EXPECT_TRUE(::mocap::testing::MatricesNear(Compute(moved), Compute(pose), 1e-9));
}

TEST_F(Lower6Angles, UpOptionHandlesAZUpRecording) {
  motion::Positions pose = StandingLower6(lower6_);
  PlaceLeg(pose, 0, 1, 2, skeleton::Side::kLeft, 25.0, 10.0, 40.0);
  PlaceLeg(pose, 3, 4, 5, skeleton::Side::kRight, -10.0, 5.0, 5.0);
  // The same body in a z-up frame: y → z, z → −y (a +90° turn about x).
  const motion::Positions z_up = RotationX(90.0) * pose;
  JointAngles::Options options;
  options.up = Eigen::Vector3d(0.0, 0.0, 2.0);  // any length
  const JointAngles z_up_angles = *JointAngles::Create(lower6_, options);
  Eigen::VectorXd out(6);
  z_up_angles.Compute(z_up, out);
  EXPECT_TRUE(::mocap::testing::MatricesNear(out, Compute(pose), 1e-9));
}

TEST_F(Lower6Angles, UndefinedAnglesAreNaN) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  {  // A missing knee: the angles that read it are NaN, the other leg is not.
    motion::Positions pose = StandingLower6(lower6_);
    pose.col(JointIndex(lower6_, "LeftKnee")).setConstant(nan);
    const Eigen::VectorXd out = Compute(pose);
    EXPECT_TRUE(std::isnan(out[AngleIndex(angles_, "left_hip_flexion")]));
    EXPECT_TRUE(std::isnan(out[AngleIndex(angles_, "left_hip_abduction")]));
    EXPECT_TRUE(std::isnan(out[AngleIndex(angles_, "left_knee_flexion")]));
    EXPECT_NEAR(out[AngleIndex(angles_, "right_hip_flexion")], 0.0, 1e-9);
    EXPECT_NEAR(out[AngleIndex(angles_, "right_knee_flexion")], 0.0, 1e-9);
  }
  {  // A knee on the hip: no thigh direction.
    motion::Positions pose = StandingLower6(lower6_);
    pose.col(JointIndex(lower6_, "RightKnee")) = pose.col(JointIndex(lower6_, "RightHip"));
    const Eigen::VectorXd out = Compute(pose);
    EXPECT_TRUE(std::isnan(out[AngleIndex(angles_, "right_hip_flexion")]));
    EXPECT_TRUE(std::isnan(out[AngleIndex(angles_, "right_knee_flexion")]));
    EXPECT_FALSE(std::isnan(out[AngleIndex(angles_, "left_knee_flexion")]));
  }
  {  // Coincident hips: no pelvis frame, nothing defined.
    motion::Positions pose = StandingLower6(lower6_);
    pose.col(JointIndex(lower6_, "RightHip")) = pose.col(JointIndex(lower6_, "LeftHip"));
    EXPECT_TRUE(Compute(pose).array().isNaN().all());
  }
  {  // Up along the hip line: no cranial axis.
    JointAngles::Options options;
    options.up = Eigen::Vector3d::UnitZ();
    const JointAngles sideways = *JointAngles::Create(lower6_, options);
    Eigen::VectorXd out(6);
    sideways.Compute(StandingLower6(lower6_), out);
    EXPECT_TRUE(out.array().isNaN().all());
  }
  {  // A pose of the wrong size.
    EXPECT_TRUE(Compute(motion::Positions::Zero(3, 4)).array().isNaN().all());
  }
}

TEST(JointAngles, ElbowAndTrunkAnglesOnCmu21) {
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  const JointAngles angles = *JointAngles::Create(cmu21, {});
  Eigen::VectorXd out(angles.angle_count());
  // Elbow flexion is acos of the segment directions: 90° and 30°, unsigned.
  angles.Compute(Cmu21Pose(cmu21, {}, {}, 0.0, 0.0, 90.0, -30.0), out);
  EXPECT_NEAR(out[AngleIndex(angles, "left_elbow_flexion")], 90.0, 1e-9);
  EXPECT_NEAR(out[AngleIndex(angles, "right_elbow_flexion")], 30.0, 1e-9);
  EXPECT_NEAR(out[AngleIndex(angles, "trunk_flexion")], 0.0, 1e-9);
  EXPECT_NEAR(out[AngleIndex(angles, "trunk_lateral_flexion")], 0.0, 1e-9);
  // Trunk lean by the trunk sequence (Cmu21Pose): 20° forward, 15° to the
  // right, then 10° backward and 5° to the left. The hip angles use the Spine
  // joint and so lean with the trunk: only the legs' own angles are read.
  for (const auto& [flexion_deg, lateral_deg] : {std::pair{20.0, 15.0}, std::pair{-10.0, -5.0}}) {
    angles.Compute(Cmu21Pose(cmu21, {}, {}, flexion_deg, lateral_deg, 0.0, 0.0), out);
    EXPECT_NEAR(out[AngleIndex(angles, "trunk_flexion")], flexion_deg, 1e-9);
    EXPECT_NEAR(out[AngleIndex(angles, "trunk_lateral_flexion")], lateral_deg, 1e-9);
    EXPECT_NEAR(out[AngleIndex(angles, "left_knee_flexion")], 0.0, 1e-5);
  }
}

TEST(JointAngles, MirroredPoseSwapsLeftAndRight) {
  // Mirror an asymmetric cmu21 pose through the sagittal plane (z → −z) and
  // swap the Left/Right joints: every left angle becomes the original right
  // one and vice versa, trunk flexion stays and lateral flexion flips.
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  const JointAngles angles = *JointAngles::Create(cmu21, {});
  const motion::Positions pose =
      Cmu21Pose(cmu21, {-15.0, -5.0, 5.0}, {35.0, 12.0, 50.0}, 12.0, 7.0, 20.0, 70.0);
  motion::Positions mirrored = pose;
  for (int j = 0; j < cmu21.joint_count(); ++j) {
    std::string name = cmu21.joint_names()[j];
    if (name.rfind("Left", 0) == 0)
      name = "Right" + name.substr(4);
    else if (name.rfind("Right", 0) == 0)
      name = "Left" + name.substr(5);
    mirrored.col(JointIndex(cmu21, name)) = pose.col(j).cwiseProduct(Eigen::Vector3d(1, 1, -1));
  }
  Eigen::VectorXd original(angles.angle_count()), mirror(angles.angle_count());
  angles.Compute(pose, original);
  angles.Compute(mirrored, mirror);
  for (int i = 0; i < angles.angle_count(); ++i) {
    std::string name = angles.definitions()[i].name;
    double expected;
    if (name.rfind("left_", 0) == 0) {
      expected = original[AngleIndex(angles, "right_" + name.substr(5))];
    } else if (name.rfind("right_", 0) == 0) {
      expected = original[AngleIndex(angles, "left_" + name.substr(6))];
    } else if (name == "trunk_lateral_flexion") {
      expected = -original[i];
    } else {
      expected = original[i];
    }
    EXPECT_NEAR(mirror[i], expected, 1e-9) << name;
  }
  // The pose really is asymmetric, so the test could fail.
  EXPECT_GT(std::abs(original[AngleIndex(angles, "left_knee_flexion")] -
                     original[AngleIndex(angles, "right_knee_flexion")]),
            10.0);
}

TEST(JointAngles, RigidMotionOfTheBodyKeepsSpineReferencedAngles) {
  // cmu21's hip and knee angles build the pelvis frame from the Spine joint,
  // so any rigid motion of the whole body leaves them.
  const skeleton::Skeleton cmu21 = *skeleton::BuiltIn("cmu21");
  const JointAngles angles = *JointAngles::Create(cmu21, {});
  const motion::Positions pose =
      Cmu21Pose(cmu21, {-15.0, -5.0, 5.0}, {35.0, 12.0, 50.0}, 12.0, 7.0, 20.0, 70.0);
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -1.0, 0.5).normalized()).toRotationMatrix();
  const motion::Positions moved = (rotation * pose).colwise() + Eigen::Vector3d(1.0, 2.0, 3.0);
  Eigen::VectorXd original(angles.angle_count()), after(angles.angle_count());
  angles.Compute(pose, original);
  angles.Compute(moved, after);
  for (int i = 0; i < angles.angle_count(); ++i) {
    const skeleton::AngleKind kind = angles.definitions()[i].kind;
    if (kind == skeleton::AngleKind::kTrunkFlexion ||
        kind == skeleton::AngleKind::kTrunkLateralFlexion) {
      continue;  // against the global vertical: these do change
    }
    EXPECT_NEAR(after[i], original[i], 1e-9) << angles.definitions()[i].name;
  }
}

TEST_F(Lower6Angles, AFlexionOffsetIsAddedToHipFlexionOnlyAndKeepsTheRange) {
  std::vector<skeleton::AngleDefinition> definitions = lower6_.angles();
  for (skeleton::AngleDefinition& angle : definitions) angle.flexion_offset_deg = 15.0;
  const JointAngles offset = *JointAngles::Create(definitions, lower6_.joint_count(), {});
  motion::Positions pose = StandingLower6(lower6_);
  // Left hip flexed 30°, abducted 10°, knee 40° (PlaceLeg, the independent construction);
  // right thigh raised to 250° of flexion (past the horizontal, behind the head).
  PlaceLeg(pose, JointIndex(lower6_, "LeftHip"), JointIndex(lower6_, "LeftKnee"),
           JointIndex(lower6_, "LeftAnkle"), skeleton::Side::kLeft, 30, 10, 40);
  PlaceLeg(pose, JointIndex(lower6_, "RightHip"), JointIndex(lower6_, "RightKnee"),
           JointIndex(lower6_, "RightAnkle"), skeleton::Side::kRight, 250, 0, 0);
  Eigen::VectorXd with(offset.angle_count());
  offset.Compute(pose, with);
  const Eigen::VectorXd without = Compute(pose);
  EXPECT_NEAR(without[AngleIndex(angles_, "left_hip_flexion")], 30.0, 1e-9);
  EXPECT_NEAR(with[AngleIndex(offset, "left_hip_flexion")], 45.0, 1e-9);
  // 250° + 15° = 265°, still inside (−90°, 270°]; 265° is not wrapped to −95°.
  EXPECT_NEAR(without[AngleIndex(angles_, "right_hip_flexion")], 250.0, 1e-9);
  EXPECT_NEAR(with[AngleIndex(offset, "right_hip_flexion")], 265.0, 1e-9);
  for (const char* name :
       {"left_hip_abduction", "right_hip_abduction", "left_knee_flexion", "right_knee_flexion"}) {
    EXPECT_NEAR(with[AngleIndex(offset, name)], without[AngleIndex(angles_, name)], 1e-12) << name;
  }
  // A thigh at 260° with +15° would be 275° > 270°: it wraps to −85°.
  PlaceLeg(pose, JointIndex(lower6_, "RightHip"), JointIndex(lower6_, "RightKnee"),
           JointIndex(lower6_, "RightAnkle"), skeleton::Side::kRight, 260, 0, 0);
  offset.Compute(pose, with);
  EXPECT_NEAR(with[AngleIndex(offset, "right_hip_flexion")], -85.0, 1e-9);
  definitions[0].flexion_offset_deg = 90.0;
  EXPECT_THAT(JointAngles::Create(definitions, lower6_.joint_count(), {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("flexion_offset_deg")));
  definitions[0].flexion_offset_deg = std::nan("");
  EXPECT_THAT(JointAngles::Create(definitions, lower6_.joint_count(), {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("flexion_offset_deg")));
}

TEST(JointAngles, OnlyKinectV2HipFlexionCarriesTheStandingOffset) {
  for (const std::string& name : skeleton::BuiltInNames()) {
    const skeleton::Skeleton built_in = *skeleton::BuiltIn(name);
    for (const skeleton::AngleDefinition& angle : built_in.angles()) {
      const bool kinect_hip = name == "kinect_v2" && angle.kind == skeleton::AngleKind::kHipFlexion;
      // 15°: the standing hip flexion of UI-PRMD's Vicon reference (builtin.cc).
      EXPECT_EQ(angle.flexion_offset_deg, kinect_hip ? 15.0 : 0.0) << name << " " << angle.name;
    }
  }
}

TEST(JointAngles, CreateRejectsBadOptionsAndIncompleteDefinitions) {
  const skeleton::Skeleton lower6 = *skeleton::BuiltIn("lower6");
  JointAngles::Options options;
  options.up = Eigen::Vector3d::Zero();
  EXPECT_THAT(JointAngles::Create(lower6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("up")));
  options.up = Eigen::Vector3d(0.0, std::numeric_limits<double>::infinity(), 0.0);
  EXPECT_THAT(JointAngles::Create(lower6, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("up")));

  std::vector<skeleton::AngleDefinition> definitions = lower6.angles();
  definitions[4].middle = skeleton::kNoJoint;  // left knee flexion without its knee
  EXPECT_THAT(JointAngles::Create(definitions, 6, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("middle")));
  definitions = lower6.angles();
  definitions[0].distal = 6;  // out of range
  EXPECT_THAT(JointAngles::Create(definitions, 6, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("distal")));
  definitions = lower6.angles();
  definitions[2].side = skeleton::Side::kCentre;  // abduction needs a side
  EXPECT_THAT(JointAngles::Create(definitions, 6, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("side")));
  for (const std::string& name : skeleton::BuiltInNames()) {
    EXPECT_TRUE(JointAngles::Create(*skeleton::BuiltIn(name), {}).ok()) << name;
  }
}

}  // namespace
}  // namespace mocap::angles
