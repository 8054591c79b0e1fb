#include "core/io/asf_amc_reader.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "core/io/bvh_reader.h"
#include "core/motion/motion.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/io/temp_file.h"
#include "tests/testing/eigen_matchers.h"
#include "tests/testing/shared_data.h"

namespace mocap::io {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

// `length 0.0254` makes one ASF unit one metre (metres = value · 0.0254 / 0.0254),
// so the hand computations below are in metres.
constexpr char kTinyAsf[] = R"(# a two-bone chain whose first bone has C = Rz(90°)
:version 1.10
:name tiny
:units
  mass 1.0
  length 0.0254
  angle deg
:documentation
  free text that the reader skips
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name a
     direction 1 0 0
     length 1
     axis 0 0 90 XYZ
    dof rx
    limits (-180.0 180.0)
  end
  begin
     id 2
     name b
     direction 1 0 0
     length 2
     axis 0 0 0 XYZ
    dof rx rz
    limits (-180.0 180.0)
           (-180.0 180.0)
  end
:hierarchy
  begin
    root a
    a b
  end
)";

constexpr char kTinyAmc[] = R"(:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 0 0 0
a 90
b 0 0
2
root 0 0 0 0 0 90
a 0
b 0 0
3
root 0 0 0 0 0 0
a 0
b 90 90
)";

TEST(AsfAmcReader, LocalRotationIsCMCInverse) {
  const std::string asf_path = WriteTempFile("tiny.asf", kTinyAsf);
  const std::string amc_path = WriteTempFile("tiny.amc", kTinyAmc);
  absl::StatusOr<AsfSkeleton> asf = ReadAsf(asf_path);
  ASSERT_THAT(asf, IsOk());
  EXPECT_DOUBLE_EQ(asf->length_to_m, 1.0);
  absl::StatusOr<std::vector<AmcFrame>> frames = ReadAmc(amc_path, *asf);
  ASSERT_THAT(frames, IsOk());
  ASSERT_EQ(frames->size(), 3u);

  // Frame 1: root at (1, 2, 3), bone a rx = 90°. C_a = Rz(90°), M_a = Rx(90°),
  // so L_a = C M C⁻¹ is 90° about C·x̂ = ŷ, i.e. Ry(90°): Ry(90°)·(1, 0, 0) = (0, 0, -1).
  // (Without C it would be Rx(90°)·x̂ = x̂: end of a at (2, 2, 3).) End of a:
  // (1, 2, 3) + 1·(0, 0, -1) = (1, 2, 2); b has no rotation of its own, so it
  // continues along Ry(90°)·x̂: (1, 2, 2) + 2·(0, 0, -1) = (1, 2, 0).
  Eigen::Matrix3Xd expected(3, 3);
  expected << 1, 1, 1,  //
      2, 2, 2,          //
      3, 2, 0;
  EXPECT_TRUE(MatricesNear(AsfForwardKinematics(*asf, (*frames)[0]), expected, 1e-12));

  // Frame 2: root RZ = 90° (C_root = I): every bone turns Rz(90°)·x̂ = ŷ:
  // a ends at (0, 1, 0), b at (0, 1, 0) + 2·(0, 1, 0) = (0, 3, 0).
  expected << 0, 0, 0,  //
      0, 1, 3,          //
      0, 0, 0;
  EXPECT_TRUE(MatricesNear(AsfForwardKinematics(*asf, (*frames)[1]), expected, 1e-12));

  // Frame 3: b has dof "rx rz", both 90°, applied rx first: M_b = Rz(90°)·Rx(90°).
  // Rx(90°)·x̂ = x̂, then Rz(90°)·x̂ = ŷ: b ends at (1, 0, 0) + 2·(0, 1, 0) = (1, 2, 0).
  // (The other order, Rx·Rz·x̂ = Rx·ŷ = ẑ, would give (1, 0, 2).)
  expected << 0, 1, 1,  //
      0, 0, 2,          //
      0, 0, 0;
  EXPECT_TRUE(MatricesNear(AsfForwardKinematics(*asf, (*frames)[2]), expected, 1e-12));
}

TEST(AsfAmcReader, FullSkeletonNamesJointsAfterBones) {
  const std::string asf_path = WriteTempFile("tiny_full.asf", kTinyAsf);
  const std::string amc_path = WriteTempFile("tiny_full.amc", kTinyAmc);
  AsfAmcOptions options;
  options.skeleton = SkeletonChoice::kFull;
  options.rate_hz = 10.0;
  absl::StatusOr<motion::Recording> recording = ReadAsfAmc(asf_path, amc_path, options);
  ASSERT_THAT(recording, IsOk());
  EXPECT_THAT(recording->skeleton.joint_names(), ::testing::ElementsAre("root", "a", "b"));
  EXPECT_THAT(recording->skeleton.parents(), ::testing::ElementsAre(-1, 0, 1));
  ASSERT_EQ(recording->frame_count(), 3);
  // 10 Hz: frame k at k · 100000 µs.
  EXPECT_EQ(recording->frames[2].capture_time_us, 200000);
  EXPECT_TRUE(recording->frames[2].confidence.isOnes());
  EXPECT_DOUBLE_EQ(recording->nominal_rate_hz, 10.0);
  // The tiny skeleton lacks the cmu21 bones: the default skeleton choice fails, naming one.
  EXPECT_THAT(ReadAsfAmc(asf_path, amc_path, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no bone 'lhipjoint'")));
}

TEST(AsfAmcReader, ReadsLimitsAndUnits) {
  absl::StatusOr<AsfSkeleton> asf = ReadAsf(WriteTempFile("tiny_limits.asf", kTinyAsf));
  ASSERT_THAT(asf, IsOk());
  ASSERT_EQ(asf->bones.size(), 2u);
  const AsfBone& b = asf->bones[1];
  ASSERT_EQ(b.limits.size(), 2u);  // the second pair sits on a continuation line
  EXPECT_DOUBLE_EQ(b.limits[1].max, 180.0 * kDegreesToRadians);  // radians
  EXPECT_EQ(b.first_value, 6 + 1);  // root's 6 values, then a's one dof
  EXPECT_EQ(asf->value_count, 6 + 1 + 2);
}

TEST(AsfAmcReader, LeftFemurOf07WalkIs0_3909m) {
  MOCAP_REQUIRE_SHARED_DATA(path, "cmu/asfamc/07-walk.asf");
  absl::StatusOr<AsfSkeleton> asf = ReadAsf(path);
  ASSERT_THAT(asf, IsOk());
  absl::StatusOr<double> femur_m = asf->BoneLengthM("lfemur");
  ASSERT_THAT(femur_m, IsOk());
  // 07-walk.asf: `length 6.92462`, × 0.0254 / 0.45 = 0.390852 m (CMU FAQ units).
  EXPECT_NEAR(*femur_m, 0.3909, 0.00005);
  EXPECT_EQ(asf->bones.size(), 30u);  // lhipjoint .. rthumb, as the file lists them
  EXPECT_THAT(asf->BoneLengthM("tail"), StatusIs(absl::StatusCode::kNotFound, HasSubstr("tail")));
}

// The CMU BVH conversion 02_01.bvh is the same motion: its joint LeftUpLeg is
// the end of ASF lhipjoint, and so on through the cmu21 names. Its values
// carry 4 decimals (root translation to 5e-5 units = 2.8e-6 m, angles to 5e-5°
// = 8.7e-7 rad, about 1e-6 m per metre of chain), so positions agree to a few
// micrometres, not to the last bit: tolerance 1e-5 m per coordinate.
constexpr double kBvhRoundingM = 1e-5;

TEST(AsfAmcReader, MatchesBvhOnTheLowerBodyAndSpine) {
  MOCAP_REQUIRE_SHARED_DATA(asf_path, "cmu/asfamc/02.asf");
  MOCAP_REQUIRE_SHARED_DATA(amc_path, "cmu/asfamc/02_01_walk.amc");
  MOCAP_REQUIRE_SHARED_DATA(bvh_path, "cmu/bvh/02_01.bvh");
  absl::StatusOr<motion::Recording> amc = ReadAsfAmc(asf_path, amc_path, {});
  absl::StatusOr<motion::Recording> bvh = ReadBvh(bvh_path, {});
  ASSERT_THAT(amc, IsOk());
  ASSERT_THAT(bvh, IsOk());
  ASSERT_EQ(amc->frame_count(), 343);
  ASSERT_EQ(bvh->frame_count(), 344);  // a T-pose first
  const skeleton::Skeleton& s = amc->skeleton;
  ASSERT_EQ(s.name(), "cmu21");
  // The conversion keeps every bone below Spine1 (legs, lowerback, upperback) as is.
  const std::vector<std::string> kept = {"Hips",         "LeftUpLeg",  "LeftLeg",  "LeftFoot",
                                         "LeftToeBase",  "RightUpLeg", "RightLeg", "RightFoot",
                                         "RightToeBase", "Spine",      "Spine1"};
  // It drops the thorax (its Neck has OFFSET 0 0 0 at Spine1), so everything
  // above Spine1 is shifted by the thorax vector, whose length is ASF ℓ_thorax.
  absl::StatusOr<AsfSkeleton> asf = ReadAsf(asf_path);
  ASSERT_THAT(asf, IsOk());
  const double thorax_m = *asf->BoneLengthM("thorax");  // 2.06807 units = 0.116729 m
  double worst_m = 0.0;
  for (int k = 0; k < amc->frame_count(); ++k) {
    const motion::Positions& p = amc->frames[k].positions_m;
    const motion::Positions& q = bvh->frames[k + 1].positions_m;
    for (const std::string& name : kept) {
      const int j = s.FindJoint(name);
      worst_m = std::max(worst_m, (p.col(j) - q.col(j)).cwiseAbs().maxCoeff());
    }
    for (const char* name : {"Neck1", "Head", "LeftArm", "RightArm"}) {
      const int j = s.FindJoint(name);
      EXPECT_NEAR((p.col(j) - q.col(j)).norm(), thorax_m, 2 * kBvhRoundingM) << name << " " << k;
    }
  }
  EXPECT_LT(worst_m, kBvhRoundingM);
  RecordProperty("max_abs_difference_m", absl::StrFormat("%.6g", worst_m));
}

TEST(AsfAmcReader, EqualsBvhJointForJointWhenMatchingTheCmuBvh) {
  MOCAP_REQUIRE_SHARED_DATA(asf_path, "cmu/asfamc/02.asf");
  MOCAP_REQUIRE_SHARED_DATA(amc_path, "cmu/asfamc/02_01_walk.amc");
  MOCAP_REQUIRE_SHARED_DATA(bvh_path, "cmu/bvh/02_01.bvh");
  // The BVH has zero-length thorax (Spine1 -> Neck OFFSET 0 0 0) and wrists
  // (LeftHand -> LeftFingerBase OFFSET 0 0 0) but keeps their rotations:
  // match_cmu_bvh does the same to the ASF.
  AsfAmcOptions options;
  options.match_cmu_bvh = true;
  absl::StatusOr<motion::Recording> amc = ReadAsfAmc(asf_path, amc_path, options);
  absl::StatusOr<motion::Recording> bvh = ReadBvh(bvh_path, {});
  ASSERT_THAT(amc, IsOk());
  ASSERT_THAT(bvh, IsOk());
  ASSERT_EQ(amc->frame_count() + 1, bvh->frame_count());
  double worst_m = 0.0;
  for (int k = 0; k < amc->frame_count(); ++k) {
    const motion::Positions& p = amc->frames[k].positions_m;
    const motion::Positions& q = bvh->frames[k + 1].positions_m;  // BVH frame 0 is a T-pose
    worst_m = std::max(worst_m, (p - q).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_m, kBvhRoundingM);
  RecordProperty("max_abs_difference_m", absl::StrFormat("%.6g", worst_m));
}

// Largest |ℓ_m(frame) - ℓ_m(frame 0)| of bone m over the recording, metres.
double MaxBoneChangeM(const motion::Recording& recording, int m) {
  const double first = motion::BoneLengths(recording.skeleton, recording.frames[0].positions_m)[m];
  double worst = 0.0;
  for (const motion::Frame& frame : recording.frames) {
    const double length = motion::BoneLengths(recording.skeleton, frame.positions_m)[m];
    worst = std::max(worst, std::abs(length - first));
  }
  return worst;
}

TEST(AsfAmcReader, BoneLengthsStayConstantOverEveryFrame) {
  MOCAP_REQUIRE_SHARED_DATA(asf_path, "cmu/asfamc/02.asf");
  MOCAP_REQUIRE_SHARED_DATA(amc_path, "cmu/asfamc/02_01_walk.amc");
  absl::StatusOr<AsfSkeleton> asf = ReadAsf(asf_path);
  ASSERT_THAT(asf, IsOk());

  // Full skeleton: bone m (of joint 1 + m) is ASF bone m, of length ℓ_m, every frame.
  AsfAmcOptions options;
  options.skeleton = SkeletonChoice::kFull;
  absl::StatusOr<motion::Recording> full = ReadAsfAmc(asf_path, amc_path, options);
  ASSERT_THAT(full, IsOk());
  ASSERT_EQ(full->skeleton.joint_count(), 31);  // root + 30 bones
  for (const motion::Frame& frame : full->frames) {
    const Eigen::VectorXd lengths = motion::BoneLengths(full->skeleton, frame.positions_m);
    for (int b = 0; b < 30; ++b) {
      EXPECT_NEAR(lengths[b], asf->bones[b].length_m, 1e-9 * asf->bones[b].length_m)
          << asf->bones[b].name;
    }
  }

  // cmu21 as the BVH conversion: every bone rigid.
  options = {};
  options.match_cmu_bvh = true;
  absl::StatusOr<motion::Recording> rigid = ReadAsfAmc(asf_path, amc_path, options);
  ASSERT_THAT(rigid, IsOk());
  const Eigen::VectorXd rigid_first =
      motion::BoneLengths(rigid->skeleton, rigid->frames[0].positions_m);
  for (int m = 0; m < rigid->skeleton.bone_count(); ++m) {
    EXPECT_LE(MaxBoneChangeM(*rigid, m), 1e-9 * rigid_first[m]) << rigid->skeleton.bones()[m].name;
  }

  // cmu21 of design.md: rigid where a cmu21 bone is one ASF bone; the five
  // that span two (a thorax or a wrist in between) flex with that joint.
  absl::StatusOr<motion::Recording> design = ReadAsfAmc(asf_path, amc_path, {});
  ASSERT_THAT(design, IsOk());
  const Eigen::VectorXd design_first =
      motion::BoneLengths(design->skeleton, design->frames[0].positions_m);
  const std::vector<std::string> spanning = {"Spine1-Neck1", "Spine1-LeftArm", "Spine1-RightArm",
                                             "LeftHand-LeftHandIndex1",
                                             "RightHand-RightHandIndex1"};
  double worst_spanning_m = 0.0;
  for (int m = 0; m < design->skeleton.bone_count(); ++m) {
    const std::string& name = design->skeleton.bones()[m].name;
    const double change_m = MaxBoneChangeM(*design, m);
    if (std::find(spanning.begin(), spanning.end(), name) == spanning.end()) {
      EXPECT_LE(change_m, 1e-9 * design_first[m]) << name;
    } else {
      // Measured on this clip: 2.6 mm (right wrist), 0.95 mm (left wrist),
      // 0.34 mm (thorax); the clavicles do not move in 02_01. 5 mm bounds them.
      EXPECT_LT(change_m, 5e-3) << name;
      worst_spanning_m = std::max(worst_spanning_m, change_m);
    }
  }
  RecordProperty("spanning_bone_change_m", absl::StrFormat("%.6g", worst_spanning_m));
}

TEST(AsfAmcReader, WalkingSpeedOf02_01IsNear1_2MetresPerSecond) {
  MOCAP_REQUIRE_SHARED_DATA(asf_path, "cmu/asfamc/02.asf");
  MOCAP_REQUIRE_SHARED_DATA(amc_path, "cmu/asfamc/02_01_walk.amc");
  absl::StatusOr<motion::Recording> walk = ReadAsfAmc(asf_path, amc_path, {});
  ASSERT_THAT(walk, IsOk());
  // 343 frames at 120 Hz: 342 / 120 = 2.85 s.
  EXPECT_NEAR(walk->duration_s(), 342.0 / 120.0, 1e-6);
  const int hips = walk->skeleton.FindJoint("Hips");
  // Y is up in the CMU data: horizontal is x and z.
  const Eigen::Vector3d start = walk->frames.front().positions_m.col(hips);
  const Eigen::Vector3d end = walk->frames.back().positions_m.col(hips);
  const double speed_m_per_s =
      std::hypot(end.x() - start.x(), end.z() - start.z()) / walk->duration_s();
  // README of the shared data: walking speeds near 1.2 m/s (typical adult gait).
  EXPECT_NEAR(speed_m_per_s, 1.2, 0.1);
  RecordProperty("speed_m_per_s", absl::StrFormat("%.6g", speed_m_per_s));
}

TEST(AsfAmcReader, ReadsEveryCmuPairOfTheSharedData) {
  // (ASF, AMC, frames) as the shared data README lists them; 01 and 11 have
  // CRLF line ends.
  const struct {
    const char* asf;
    const char* amc;
    int frames;
  } kPairs[] = {{"01.asf", "01_01.amc", 2751},
                {"02.asf", "02_01_walk.amc", 343},
                {"02.asf", "02_02-walk.amc", 298},
                {"07-walk.asf", "07_01-walk.amc", 316},
                {"07-walk.asf", "07_02-walk.amc", 415},
                {"07-walk.asf", "07_04-walk.amc", 449},
                {"07-walk.asf", "07_05-walk.amc", 517},
                {"07-walk.asf", "07_06-walk.amc", 417},
                {"09-run.asf", "09_06-run.amc", 141},
                {"11.asf", "11_01.amc", 597},
                {"16.asf", "16_24.amc", 297}};
  for (const auto& pair : kPairs) {
    const std::optional<std::string> asf =
        mocap::testing::SharedDataFile(std::string("cmu/asfamc/") + pair.asf);
    const std::optional<std::string> amc =
        mocap::testing::SharedDataFile(std::string("cmu/asfamc/") + pair.amc);
    if (!asf || !amc) GTEST_SKIP() << "shared data " << pair.amc << " is absent";
    absl::StatusOr<AsfSkeleton> skeleton = ReadAsf(*asf);
    ASSERT_THAT(skeleton, IsOk());
    // README: femur lengths 0.37-0.44 m.
    EXPECT_GT(*skeleton->BoneLengthM("lfemur"), 0.37) << pair.asf;
    EXPECT_LT(*skeleton->BoneLengthM("lfemur"), 0.44) << pair.asf;
    absl::StatusOr<motion::Recording> recording = ReadAsfAmc(*asf, *amc, {});
    ASSERT_THAT(recording, IsOk());
    EXPECT_EQ(recording->frame_count(), pair.frames) << pair.amc;
  }
}

TEST(AsfAmcReader, RunningSpeedOf09_06IsNear3_6MetresPerSecond) {
  MOCAP_REQUIRE_SHARED_DATA(asf_path, "cmu/asfamc/09-run.asf");
  MOCAP_REQUIRE_SHARED_DATA(amc_path, "cmu/asfamc/09_06-run.amc");
  absl::StatusOr<motion::Recording> run = ReadAsfAmc(asf_path, amc_path, {});
  ASSERT_THAT(run, IsOk());
  const Eigen::Vector3d start = run->frames.front().positions_m.col(0);  // Hips
  const Eigen::Vector3d end = run->frames.back().positions_m.col(0);
  const double speed_m_per_s =
      std::hypot(end.x() - start.x(), end.z() - start.z()) / run->duration_s();
  // README of the shared data: the run comes out near 3.6 m/s.
  EXPECT_NEAR(speed_m_per_s, 3.6, 0.2);
  RecordProperty("speed_m_per_s", absl::StrFormat("%.6g", speed_m_per_s));
}

TEST(AsfAmcReader, DecimationKeepsEveryNthFrameAndItsTime) {
  MOCAP_REQUIRE_SHARED_DATA(asf_path, "cmu/asfamc/02.asf");
  MOCAP_REQUIRE_SHARED_DATA(amc_path, "cmu/asfamc/02_01_walk.amc");
  AsfAmcOptions options;
  options.decimation = 4;
  absl::StatusOr<motion::Recording> full = ReadAsfAmc(asf_path, amc_path, {});
  absl::StatusOr<motion::Recording> slow = ReadAsfAmc(asf_path, amc_path, options);
  ASSERT_THAT(full, IsOk());
  ASSERT_THAT(slow, IsOk());
  // Frames 0, 4, ..., 340: ceil(343 / 4) = 86, as motion::Decimate keeps them.
  const motion::Recording expected = motion::Decimate(*full, 4);
  ASSERT_EQ(slow->frame_count(), 86);
  ASSERT_EQ(expected.frame_count(), 86);
  EXPECT_DOUBLE_EQ(slow->nominal_rate_hz, 30.0);
  for (int k = 0; k < slow->frame_count(); ++k) {
    EXPECT_EQ(slow->frames[k].capture_time_us, motion::UniformTimeUs(4 * k, 120.0));
    EXPECT_TRUE(MatricesNear(slow->frames[k].positions_m, expected.frames[k].positions_m, 0.0));
  }
}

TEST(AsfAmcOptions, ValidateRejectsBadRateAndDecimation) {
  EXPECT_THAT(AsfAmcOptions{}.Validate(), IsOk());
  AsfAmcOptions options;
  options.rate_hz = 0.0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("rate_hz")));
  options = {};
  options.decimation = 0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("decimation")));
  EXPECT_THAT(ReadAsfAmc("a.asf", "b.amc", options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("decimation")));
}

// kTinyAsf with `from` replaced by `to`.
std::string TinyAsfWith(const std::string& from, const std::string& to) {
  return ReplacedOnce(kTinyAsf, from, to);
}

TEST(AsfReader, RejectsBadInputNamingFileAndLine) {
  EXPECT_THAT(ReadAsf(TempPath("does_not_exist.asf")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("does_not_exist.asf")));
  EXPECT_THAT(ReadAsf(WriteTempFile("empty.asf", "")),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty.asf: empty file")));
  // Truncated inside the second bone.
  const std::string text = kTinyAsf;
  EXPECT_THAT(ReadAsf(WriteTempFile("truncated.asf", text.substr(0, text.find("name b")))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("truncated.asf:25: file ends inside this bone")));
  EXPECT_THAT(ReadAsf(WriteTempFile("count.asf", TinyAsfWith("direction 1 0 0", "direction 1 0"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("count.asf:19: expected 3 values for 'direction', got 2")));
  EXPECT_THAT(ReadAsf(WriteTempFile("number.asf", TinyAsfWith("length 1\n", "length one\n"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("number.asf:20: 'one' is not a number")));
  EXPECT_THAT(ReadAsf(WriteTempFile("nan.asf", TinyAsfWith("length 1\n", "length nan\n"))),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'nan' is not a number")));
  EXPECT_THAT(ReadAsf(WriteTempFile("unknown.asf", TinyAsfWith("a b\n", "a c\n"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("unknown.asf:38: unknown bone 'c' in :hierarchy")));
  EXPECT_THAT(ReadAsf(WriteTempFile("orphan.asf", TinyAsfWith("    a b\n", ""))),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'b' is not in :hierarchy")));
  EXPECT_THAT(ReadAsf(WriteTempFile("dof.asf", TinyAsfWith("dof rx rz", "dof rx rw"))),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("unknown dof 'rw'")));
  EXPECT_THAT(
      ReadAsf(WriteTempFile("limits.asf", TinyAsfWith("           (-180.0 180.0)\n", ""))),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("expected 2 limits for 'b', got 1")));
  EXPECT_THAT(ReadAsf(WriteTempFile("axis.asf", TinyAsfWith("axis 0 0 90 XYZ", "axis 0 0 90 XXZ"))),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("not an axis order")));
  EXPECT_THAT(
      ReadAsf(WriteTempFile("cycle.asf", TinyAsfWith("    root a\n", "    b a\n"))),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'a' is not connected to the root")));
  EXPECT_THAT(ReadAsf(WriteTempFile("angle.asf", TinyAsfWith("angle deg", "angle grad"))),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("unknown angle unit 'grad'")));
}

// kTinyAmc with `from` replaced by `to`.
std::string TinyAmcWith(const std::string& from, const std::string& to) {
  return ReplacedOnce(kTinyAmc, from, to);
}

TEST(AmcReader, RejectsBadInputNamingFileAndLine) {
  absl::StatusOr<AsfSkeleton> asf = ReadAsf(WriteTempFile("tiny_bad.asf", kTinyAsf));
  ASSERT_THAT(asf, IsOk());
  EXPECT_THAT(ReadAmc(TempPath("missing.amc"), *asf),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("missing.amc")));
  EXPECT_THAT(ReadAmc(WriteTempFile("empty.amc", "\n\n"), *asf),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty.amc: empty file")));
  EXPECT_THAT(
      ReadAmc(WriteTempFile("header_only.amc", ":FULLY-SPECIFIED\n:DEGREES\n"), *asf),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("header_only.amc: no frames")));
  // A frame missing a bone before the last frame is damage.
  EXPECT_THAT(ReadAmc(WriteTempFile("missing_b.amc", TinyAmcWith("b 0 0\n2", "2")), *asf),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("missing_b.amc:3: frame 1 has no values for 'b'")));
  EXPECT_THAT(ReadAmc(WriteTempFile("count.amc", TinyAmcWith("b 0 0\n2", "b 0\n2")), *asf),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("count.amc:6: expected 2 values for 'b', got 1")));
  EXPECT_THAT(ReadAmc(WriteTempFile("number.amc", TinyAmcWith("a 90", "a 9O")), *asf),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("number.amc:5: '9O' is not a number (value 1 of 'a')")));
  EXPECT_THAT(ReadAmc(WriteTempFile("inf.amc", TinyAmcWith("a 90", "a inf")), *asf),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'inf' is not a number")));
  EXPECT_THAT(ReadAmc(WriteTempFile("unknown.amc", TinyAmcWith("a 90", "lfemur 90")), *asf),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("unknown.amc:5: unknown bone 'lfemur'")));
  EXPECT_THAT(ReadAmc(WriteTempFile("twice.amc", TinyAmcWith("b 0 0\n2", "b 0 0\nb 0 0\n2")), *asf),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'b' twice in frame 1")));
  EXPECT_THAT(ReadAmc(WriteTempFile("skip.amc", TinyAmcWith("\n3\n", "\n4\n")), *asf),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("frame 4 follows frame 2")));
  EXPECT_THAT(ReadAmc(WriteTempFile("orphan.amc", "a 90\n"), *asf),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("orphan.amc:1: values for 'a' before the first frame number")));
}

TEST(AmcReader, KeepsTheCompleteFramesBeforeACutOffLastFrame) {
  absl::StatusOr<AsfSkeleton> asf = ReadAsf(WriteTempFile("tiny_cut.asf", kTinyAsf));
  ASSERT_THAT(asf, IsOk());
  const std::string text = kTinyAmc;
  // Cut after frame 3's bone a (b missing), and inside b's line ("b 90").
  for (const std::string& cut :
       {text.substr(0, text.rfind("b 90")), text.substr(0, text.rfind(" 90"))}) {
    std::vector<std::string> warnings;
    absl::StatusOr<std::vector<AmcFrame>> frames =
        ReadAmc(WriteTempFile("cut.amc", cut), *asf, &warnings);
    ASSERT_THAT(frames, IsOk());
    ASSERT_EQ(frames->size(), 2u);
    EXPECT_EQ(frames->back().number, 2);
    ASSERT_EQ(warnings.size(), 1u);
    EXPECT_THAT(warnings[0], HasSubstr("cut.amc:"));
    EXPECT_THAT(warnings[0], HasSubstr("the last frame (3) is cut off; kept the 2 complete"));
  }
}

// Every prefix of a valid file is either still valid or INVALID_ARGUMENT:
// never a crash, never another code.
TEST(AsfAmcReader, EveryTruncationIsAnErrorOrValidNeverACrash) {
  const std::string asf_text = kTinyAsf;
  for (size_t length = 0; length < asf_text.size(); ++length) {
    absl::StatusOr<AsfSkeleton> asf =
        ReadAsf(WriteTempFile("prefix.asf", asf_text.substr(0, length)));
    if (!asf.ok()) {
      EXPECT_EQ(asf.status().code(), absl::StatusCode::kInvalidArgument) << length;
    }
  }
  absl::StatusOr<AsfSkeleton> asf = ReadAsf(WriteTempFile("whole.asf", kTinyAsf));
  ASSERT_THAT(asf, IsOk());
  const std::string amc_text = kTinyAmc;
  int valid = 0;
  for (size_t length = 0; length < amc_text.size(); ++length) {
    absl::StatusOr<std::vector<AmcFrame>> frames =
        ReadAmc(WriteTempFile("prefix.amc", amc_text.substr(0, length)), *asf);
    if (frames.ok()) {
      ++valid;
    } else {
      EXPECT_EQ(frames.status().code(), absl::StatusCode::kInvalidArgument) << length;
    }
  }
  // Valid: every prefix that holds frame 1 whole: ending frame 1 ("...b 0 0"
  // and "...b 0 0\n") or reaching into frame 2 or 3, whose cut-off last frame
  // is dropped. Counted below from the text itself.
  const size_t frame1_end = amc_text.find("b 0 0") + std::string("b 0 0").size();
  EXPECT_EQ(valid, static_cast<int>(amc_text.size() - frame1_end));
}

}  // namespace
}  // namespace mocap::io
