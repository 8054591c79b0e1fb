#include "core/io/bvh_reader.h"

#include <cmath>
#include <optional>
#include <string>
#include <vector>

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

// A root with two rotation channels in `order` and an End Site one unit up.
std::string TwoRotationChain(const std::string& order) {
  return "HIERARCHY\n"
         "ROOT A\n"
         "{\n"
         "  OFFSET 0 0 0\n"
         "  CHANNELS 2 " +
         order +
         "\n"
         "  End Site\n"
         "  {\n"
         "    OFFSET 0 1 0\n"
         "  }\n"
         "}\n"
         "MOTION\n"
         "Frames: 1\n"
         "Frame Time: 0.5\n"
         "90 90\n";
}

BvhOptions FullInMetres() {
  BvhOptions options;
  options.scale_to_m = 1.0;
  options.skeleton = SkeletonChoice::kFull;
  return options;
}

TEST(BvhReader, ComposesRotationChannelsInListedOrder) {
  // "Zrotation Xrotation" 90 90: R = Rz(90°)·Rx(90°). On ŷ: Rx(90°)·ŷ = ẑ,
  // Rz(90°)·ẑ = ẑ, so the End Site is at (0, 0, 1).
  absl::StatusOr<motion::Recording> zx =
      ReadBvh(WriteTempFile("zx.bvh", TwoRotationChain("Zrotation Xrotation")), FullInMetres());
  ASSERT_THAT(zx, IsOk());
  EXPECT_THAT(zx->skeleton.joint_names(), ::testing::ElementsAre("A", "A_End"));
  Eigen::Matrix3Xd expected(3, 2);
  expected << 0, 0,  //
      0, 0,          //
      0, 1;
  EXPECT_TRUE(MatricesNear(zx->frames[0].positions_m, expected, 1e-12));

  // "Xrotation Zrotation" 90 90: R = Rx(90°)·Rz(90°). Rz(90°)·ŷ = -x̂, and
  // Rx(90°) leaves x̂ alone: (-1, 0, 0).
  absl::StatusOr<motion::Recording> xz =
      ReadBvh(WriteTempFile("xz.bvh", TwoRotationChain("Xrotation Zrotation")), FullInMetres());
  ASSERT_THAT(xz, IsOk());
  expected << 0, -1,  //
      0, 0,           //
      0, 0;
  EXPECT_TRUE(MatricesNear(xz->frames[0].positions_m, expected, 1e-12));
}

constexpr char kThreeJointChain[] = R"(HIERARCHY
ROOT Root
{
	OFFSET 0 0 0
	CHANNELS 4 Xposition Yposition Zposition Yrotation
	JOINT Child
	{
		OFFSET 1 0 0
		CHANNELS 1 Zrotation
		End Site
		{
			OFFSET 1 0 0
		}
	}
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 2 3 90 90
0 0 0 0 0
)";

TEST(BvhReader, ChainsParentRotationsAndTranslations) {
  BvhOptions options = FullInMetres();
  options.scale_to_m = 0.5;  // every length halves
  absl::StatusOr<motion::Recording> chain =
      ReadBvh(WriteTempFile("chain.bvh", kThreeJointChain), options);
  ASSERT_THAT(chain, IsOk());
  ASSERT_EQ(chain->frame_count(), 2);
  // Frame 0, in file units: root at (1, 2, 3) turned Ry(90°); Child at
  // root + Ry(90°)·(1, 0, 0) = (1, 2, 3) + (0, 0, -1) = (1, 2, 2); its
  // rotation Ry(90°)·Rz(90°) takes the End Site offset x̂ to Ry(90°)·ŷ = ŷ:
  // (1, 3, 2). Halved by scale_to_m = 0.5.
  Eigen::Matrix3Xd expected(3, 3);
  expected << 1, 1, 1,  //
      2, 2, 3,          //
      3, 2, 2;
  EXPECT_TRUE(MatricesNear(chain->frames[0].positions_m, 0.5 * expected, 1e-12));
  // Frame 1: rest pose along x: 0, 1, 2 units.
  expected << 0, 1, 2,  //
      0, 0, 0,          //
      0, 0, 0;
  EXPECT_TRUE(MatricesNear(chain->frames[1].positions_m, 0.5 * expected, 1e-12));
  // Frame Time 0.0333333 s: frame 1 at 33333 µs; 30.00003 Hz nominal.
  EXPECT_EQ(chain->frames[1].capture_time_us, 33333);
  EXPECT_NEAR(chain->nominal_rate_hz, 1.0 / 0.0333333, 1e-9);
  // The tiny names are neither CMU set: cmu21 fails, naming what is missing.
  EXPECT_THAT(ReadBvh(TempPath("chain.bvh"), {}),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("cannot map to cmu21: no joints named Hips, LeftUpLeg")));
}

TEST(BvhReader, Reads02_01WithItsChannels) {
  MOCAP_REQUIRE_SHARED_DATA(path, "cmu/bvh/02_01.bvh");
  absl::StatusOr<BvhFile> bvh = ReadBvhFile(path);
  ASSERT_THAT(bvh, IsOk());
  // 31 joints (6 + 30·3 = 96 channels) and 7 End Sites, from the file's HIERARCHY.
  EXPECT_EQ(bvh->joints.size(), 38u);
  EXPECT_EQ(bvh->channel_count, 96);
  EXPECT_EQ(bvh->frame_count(), 344);
  EXPECT_DOUBLE_EQ(bvh->frame_time_s, 0.0083333);
  const int left_up_leg = bvh->FindJoint("LeftUpLeg");
  ASSERT_GE(left_up_leg, 0);
  EXPECT_EQ(bvh->joints[left_up_leg].parent, bvh->FindJoint("LHipJoint"));
  EXPECT_TRUE(bvh->joints[bvh->FindJoint("LeftToeBase_End")].end_site);
  // Frame 1's first values: "10.4194 16.7048 -30.1003 -3.0091".
  EXPECT_DOUBLE_EQ(bvh->values(0, 1), 10.4194);
  EXPECT_DOUBLE_EQ(bvh->values(3, 1), -3.0091);
}

// Lengths of cmu21 bones stay those of the BVH OFFSETs through the motion.
TEST(BvhReader, Maps3dsMaxNamesToCmu21WithConstantBones) {
  MOCAP_REQUIRE_SHARED_DATA(path, "cmu/bvh/131_01_3dsmax.bvh");
  BvhOptions options;
  options.decimation = 10;  // 100 of the 994 frames keep the test fast
  absl::StatusOr<motion::Recording> take = ReadBvh(path, options);
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->skeleton.name(), "cmu21");
  EXPECT_EQ(take->frame_count(), 100);
  const skeleton::Skeleton& s = take->skeleton;
  // LeftFoot (3dsMax LeftAnkle) hangs off LeftLeg (LeftKnee) by LeftAnkle's
  // OFFSET 2.36770 -6.50520 0, and LeftHandIndex1 (LFingers) off LeftHand
  // (LeftWrist) by lhand's OFFSET 0 plus LFingers' OFFSET 0 -0.657810 0.
  const double shank_m = std::hypot(2.36770, -6.50520) * kCmuUnitToM;
  const double hand_m = 0.657810 * kCmuUnitToM;
  for (const motion::Frame& frame : take->frames) {
    const motion::Positions& p = frame.positions_m;
    EXPECT_NEAR((p.col(s.FindJoint("LeftFoot")) - p.col(s.FindJoint("LeftLeg"))).norm(), shank_m,
                1e-9);
    EXPECT_NEAR((p.col(s.FindJoint("LeftHandIndex1")) - p.col(s.FindJoint("LeftHand"))).norm(),
                hand_m, 1e-9);
  }
}

TEST(BvhReader, ReadsEveryCmuBvhOfTheSharedDataAsCmu21) {
  const struct {
    const char* file;
    int frames;  // each file's "Frames:"
  } kFiles[] = {{"01_14.bvh", 2339}, {"02_01.bvh", 344}, {"131_01_3dsmax.bvh", 994}};
  for (const auto& file : kFiles) {
    const std::optional<std::string> path =
        mocap::testing::SharedDataFile(std::string("cmu/bvh/") + file.file);
    if (!path) GTEST_SKIP() << "shared data " << file.file << " is absent";
    absl::StatusOr<motion::Recording> take = ReadBvh(*path, {});
    ASSERT_THAT(take, IsOk());
    EXPECT_EQ(take->frame_count(), file.frames) << file.file;
    EXPECT_EQ(take->skeleton.joint_count(), 21);
    // Frame Time .0083333 s: 120 Hz.
    EXPECT_NEAR(take->nominal_rate_hz, 120.0, 0.01);
  }
}

TEST(BvhReader, SkipsTheLeadingTPose) {
  MOCAP_REQUIRE_SHARED_DATA(path, "cmu/bvh/02_01.bvh");
  BvhOptions options;
  options.skip_frames = 1;
  absl::StatusOr<motion::Recording> all = ReadBvh(path, {});
  absl::StatusOr<motion::Recording> walk = ReadBvh(path, options);
  ASSERT_THAT(all, IsOk());
  ASSERT_THAT(walk, IsOk());
  ASSERT_EQ(walk->frame_count(), 343);
  EXPECT_EQ(walk->frames[0].capture_time_us, 0);
  EXPECT_TRUE(MatricesNear(walk->frames[0].positions_m, all->frames[1].positions_m, 0.0));
  options.skip_frames = 344;
  EXPECT_THAT(ReadBvh(path, options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("leaves none of 344")));
}

TEST(BvhOptions, ValidateRejectsBadValues) {
  EXPECT_THAT(BvhOptions{}.Validate(), IsOk());
  BvhOptions options;
  options.scale_to_m = -1.0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("scale_to_m")));
  options = {};
  options.skip_frames = -1;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("skip_frames")));
  options = {};
  options.decimation = 0;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("decimation")));
}

// kThreeJointChain with `from` replaced by `to`.
std::string ChainWith(const std::string& from, const std::string& to) {
  return ReplacedOnce(kThreeJointChain, from, to);
}

TEST(BvhReader, RejectsBadInputNamingFileAndLine) {
  EXPECT_THAT(ReadBvhFile(TempPath("absent.bvh")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("absent.bvh")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("empty.bvh", " \n")),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty.bvh: empty file")));
  // Truncated in the motion table before any complete frame.
  const std::string text = kThreeJointChain;
  EXPECT_THAT(
      ReadBvhFile(WriteTempFile("short.bvh", text.substr(0, text.rfind("1 2 3 90 90")))),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("file ends after 0 of 2 frames")));
  // Truncated in the hierarchy.
  EXPECT_THAT(ReadBvhFile(WriteTempFile("cut.bvh", text.substr(0, text.find("End Site")))),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("cut.bvh:")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("values.bvh", ChainWith("1 2 3 90 90", "1 2 3 90"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("values.bvh:19: expected 5 values in frame 0, got 4")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("nan.bvh", ChainWith("1 2 3 90 90", "1 2 nan 90 90"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("nan.bvh:19: 'nan' is not a number (value 3 of frame 0)")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("offset.bvh", ChainWith("OFFSET 1 0 0", "OFFSET 1 x 0"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("offset.bvh:8: 'x' is not a number (OFFSET of 'Child')")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("channel.bvh", ChainWith("1 Zrotation", "1 Wrotation"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("channel.bvh:9: unknown channel 'Wrotation'")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("channels.bvh", ChainWith("CHANNELS 1", "CHANNELS 2"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("channels.bvh:9: CHANNELS of 'Child' says 2, lists 1")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("keyword.bvh", ChainWith("JOINT Child", "BONE Child"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("keyword.bvh:6: unknown keyword 'BONE'")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("frames.bvh", ChainWith("Frames: 2", "Frames: 1"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("frames.bvh:20: more frames than 'Frames: 1'")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("time.bvh", ChainWith("Time: 0.0333333", "Time: 0"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("time.bvh:18: expected 'Frame Time: <seconds > 0>'")));
  EXPECT_THAT(
      ReadBvhFile(WriteTempFile("twice.bvh", ChainWith("JOINT Child", "JOINT Root"))),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("twice.bvh:6: joint 'Root' twice")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("roots.bvh", ChainWith("}\nMOTION", "}\nROOT B\nMOTION"))),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("a second ROOT")));
  EXPECT_THAT(ReadBvhFile(WriteTempFile("nomotion.bvh", text.substr(0, text.find("MOTION")))),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no MOTION section")));
}

// Every prefix of a valid file is either still valid or INVALID_ARGUMENT.
TEST(BvhReader, KeepsTheCompleteFramesOfAFileCutOffInItsMotion) {
  const std::string text = kThreeJointChain;
  // Cut before frame 1's line, and inside it.
  for (const std::string& cut :
       {text.substr(0, text.rfind("0 0 0 0 0")), text.substr(0, text.rfind(" 0 0"))}) {
    absl::StatusOr<BvhFile> bvh = ReadBvhFile(WriteTempFile("cut_motion.bvh", cut));
    ASSERT_THAT(bvh, IsOk());
    EXPECT_EQ(bvh->frame_count(), 1);
    ASSERT_EQ(bvh->warnings.size(), 1u);
    EXPECT_THAT(bvh->warnings[0], HasSubstr("cut_motion.bvh:"));
    EXPECT_THAT(bvh->warnings[0],
                HasSubstr("the file ends inside frame 1 of 2 (cut off); kept the 1 complete"));
  }
}

TEST(BvhReader, EveryTruncationIsAnErrorOrValidNeverACrash) {
  const std::string text = kThreeJointChain;
  for (size_t length = 0; length < text.size(); ++length) {
    absl::StatusOr<BvhFile> bvh = ReadBvhFile(WriteTempFile("prefix.bvh", text.substr(0, length)));
    if (!bvh.ok()) {
      EXPECT_EQ(bvh.status().code(), absl::StatusCode::kInvalidArgument) << length;
    }
  }
}

}  // namespace
}  // namespace mocap::io
