#include "core/io/trc_reader.h"

#include <cmath>
#include <string>

#include "core/io/trc_writer.h"
#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/io/temp_file.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::io {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

// A Pose2Sim-style file: millimetres, marker names that are not a built-in's.
constexpr char kPose2SimTrc[] =
    "PathFileType\t4\t(X/Y/Z)\twalk.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
    "OrigNumFrames\n"
    "60.00\t60.00\t3\t3\tmm\t60.00\t1\t3\n"
    "Frame#\tTime\tRHip\t\t\tRKnee\t\t\tNose\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\n"
    "\n"
    "1\t0.000\t100\t900\t0\t100\t480\t20\t0\t1600\t0\n"
    "2\t0.0166667\t101\t900\t0\t\t\t\t0\t1600\t0\n"
    "3\t0.0333333\t102\t900\t0\t102\t480\t20\t0\t1600\t0\n";

TEST(TrcReader, ReadsWhatWriteTrcWritesBackToItsPrecision) {
  motion::Recording take;
  take.skeleton = *skeleton::BuiltIn("lower6");
  take.nominal_rate_hz = 30.0;
  for (int k = 0; k < 3; ++k) {
    motion::Frame frame = motion::Frame::Zero(6, motion::UniformTimeUs(k, 30.0));
    for (int j = 0; j < 6; ++j) {
      frame.positions_m.col(j) = Eigen::Vector3d(0.1 * j + 0.0123456789, 0.9 - 0.1 * j, 0.01 * k);
    }
    take.frames.push_back(frame);
  }
  const std::string path = TempPath("round.trc");
  ASSERT_THAT(WriteTrc(path, take), IsOk());
  absl::StatusOr<motion::Recording> back = ReadTrc(path);
  ASSERT_THAT(back, IsOk());
  EXPECT_EQ(back->skeleton.name(), "lower6");  // the built-in that matches all six markers
  EXPECT_EQ(back->nominal_rate_hz, 30.0);      // DataRate
  ASSERT_EQ(back->frame_count(), 3);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(back->frames[k].capture_time_us, take.frames[k].capture_time_us);
    // WriteTrc prints "%.6f" metres: half a micrometre of rounding.
    EXPECT_TRUE(MatricesNear(back->frames[k].positions_m, take.frames[k].positions_m, 5e-7));
  }
  EXPECT_TRUE(back->warnings.empty());
}

TEST(TrcReader, MapsMarkersThroughAJointMapInTheHeadersUnits) {
  absl::StatusOr<ColumnMap> map =
      ColumnMap::Parse("map.csv", "column_name,joint\nRHip,RightHip\nRKnee,RightKnee\n");
  ASSERT_THAT(map, IsOk());
  TrcReadOptions options;
  options.joint_map = *map;
  absl::StatusOr<motion::Recording> take =
      ReadTrc(WriteTempFile("pose2sim.trc", kPose2SimTrc), options);
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->skeleton.name(), "lower6");
  EXPECT_EQ(take->nominal_rate_hz, 60.0);
  ASSERT_EQ(take->frame_count(), 3);
  const int hip = take->skeleton.FindJoint("RightHip");
  const int knee = take->skeleton.FindJoint("RightKnee");
  // mm -> m.
  EXPECT_TRUE(
      MatricesNear(take->frames[0].positions_m.col(knee), Eigen::Vector3d(0.1, 0.48, 0.02), 1e-15));
  EXPECT_TRUE(
      MatricesNear(take->frames[1].positions_m.col(hip), Eigen::Vector3d(0.101, 0.9, 0), 1e-15));
  // Frame 2's RKnee cells are empty: missing there; LeftHip has no marker: missing everywhere.
  EXPECT_EQ(take->frames[1].confidence[knee], 0.0);
  EXPECT_EQ(take->frames[2].confidence[knee], 1.0);
  EXPECT_EQ(take->frames[0].confidence[take->skeleton.FindJoint("LeftHip")], 0.0);
  // Nose names no joint of lower6: ignored, with a warning.
  ASSERT_EQ(take->warnings.size(), 1u);
  EXPECT_THAT(take->warnings[0], HasSubstr("pose2sim.trc:4: ignored 1 marker(s)"));
  EXPECT_THAT(take->warnings[0], HasSubstr("'Nose'"));
  // --units overrides the header: cm makes every value 10 times longer.
  options.units = "cm";
  absl::StatusOr<motion::Recording> cm =
      ReadTrc(WriteTempFile("pose2sim_cm.trc", kPose2SimTrc), options);
  ASSERT_THAT(cm, IsOk());
  EXPECT_NEAR(cm->frames[0].positions_m(1, knee), 4.8, 1e-12);
}

TEST(TrcReader, KeepsTheCompleteFramesBeforeACutOffLastRow) {
  std::string text = kPose2SimTrc;
  text.resize(text.size() - std::string("\t20\t0\t1600\t0\n").size());
  absl::StatusOr<ColumnMap> map = ColumnMap::Parse("map.csv", "RHip,RightHip\nRKnee,RightKnee\n");
  ASSERT_THAT(map, IsOk());
  TrcReadOptions options;
  options.joint_map = *map;
  absl::StatusOr<motion::Recording> take = ReadTrc(WriteTempFile("cut.trc", text), options);
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->frame_count(), 2);
  ASSERT_EQ(take->warnings.size(), 2u);
  EXPECT_THAT(take->warnings[1], HasSubstr("cut.trc:9: the last frame is cut off (7 of 11"));
}

TEST(TrcReader, RejectsBadInputNamingFileAndLine) {
  EXPECT_THAT(ReadTrc(TempPath("absent.trc")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("absent.trc")));
  EXPECT_THAT(ReadTrc(WriteTempFile("empty.trc", "\n")),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty.trc: empty file")));
  std::string text = kPose2SimTrc;
  EXPECT_THAT(
      ReadTrc(WriteTempFile("headless.trc", text.substr(text.find("1\t0.000")))),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("headless.trc:1: not a TRC file")));
  EXPECT_THAT(
      ReadTrc(WriteTempFile("units.trc", ReplacedOnce(kPose2SimTrc, "\tmm\t", "\tyd\t"))),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("units.trc:3: unknown units 'yd'")));
  EXPECT_THAT(ReadTrc(WriteTempFile("count.trc", ReplacedOnce(kPose2SimTrc, "\t3\tmm", "\t4\tmm"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("count.trc:4: 3 marker names, but NumMarkers is 4")));
  // Without a map no marker names a built-in joint.
  // (Nose would match azure_kinect's NOSE, ignoring case; Chin matches nothing.)
  EXPECT_THAT(ReadTrc(WriteTempFile("names.trc", ReplacedOnce(kPose2SimTrc, "Nose", "Chin"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("names.trc:4: no marker names a joint")));
  TrcReadOptions cmu21;
  cmu21.skeleton = "cmu21";
  absl::StatusOr<ColumnMap> map = ColumnMap::Parse("m.csv", "RHip,RightHip\n");
  ASSERT_THAT(map, IsOk());
  cmu21.joint_map = *map;
  EXPECT_THAT(ReadTrc(WriteTempFile("map.trc", kPose2SimTrc), cmu21),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no marker names a joint")));
  TrcReadOptions lower6;
  lower6.joint_map = *map;
  EXPECT_THAT(
      ReadTrc(WriteTempFile("word.trc", ReplacedOnce(kPose2SimTrc, "\t101\t", "\tabc\t")), lower6),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("word.trc:8: 'abc' is not a number (RHip X)")));
  EXPECT_THAT(
      ReadTrc(WriteTempFile("back.trc", ReplacedOnce(kPose2SimTrc, "0.0333333", "0.01")), lower6),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("back.trc:9: Time 0.01 s does not increase")));
}

TEST(ColumnMap, ParsesAndRejectsBadLines) {
  absl::StatusOr<ColumnMap> map = ColumnMap::Parse("m.csv", "# comment\nA,Hips\n\nB , LeftLeg\n");
  ASSERT_THAT(map, IsOk());
  EXPECT_EQ(map->JointFor("B"), "LeftLeg");
  EXPECT_EQ(map->JointFor("C"), "");
  EXPECT_THAT(ColumnMap::Parse("m.csv", "A,Hips,x\n"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("m.csv:1: expected")));
  EXPECT_THAT(ColumnMap::Parse("m.csv", "A,Hips\nA,Spine\n"),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("m.csv:2: column 'A' mapped twice (first on line 1)")));
  EXPECT_THAT(ColumnMap::Parse("m.csv", "column_name,joint\n"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no 'column_name,joint'")));
  EXPECT_THAT(ColumnMap::Read(TempPath("no_map.csv")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no_map.csv")));
  EXPECT_THAT(map->CheckJoints(*skeleton::BuiltIn("lower6")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("m.csv:2: joint 'Hips' is not a joint of lower6")));
  EXPECT_EQ(*UnitsToMetres("MM"), 0.001);
  EXPECT_EQ(*UnitsToMetres("cm"), 0.01);
  EXPECT_EQ(*UnitsToMetres("meters"), 1.0);
  EXPECT_THAT(UnitsToMetres("ft"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("unknown units 'ft'")));
}

// Every prefix of a valid file is either still valid or INVALID_ARGUMENT.
TEST(TrcReader, EveryTruncationIsAnErrorOrValidNeverACrash) {
  absl::StatusOr<ColumnMap> map = ColumnMap::Parse("map.csv", "RHip,RightHip\nRKnee,RightKnee\n");
  ASSERT_THAT(map, IsOk());
  TrcReadOptions options;
  options.joint_map = *map;
  const std::string text = kPose2SimTrc;
  for (size_t length = 0; length < text.size(); ++length) {
    absl::StatusOr<motion::Recording> take =
        ReadTrc(WriteTempFile("prefix.trc", text.substr(0, length)), options);
    if (!take.ok()) {
      EXPECT_EQ(take.status().code(), absl::StatusCode::kInvalidArgument) << length;
    }
  }
}

}  // namespace
}  // namespace mocap::io
