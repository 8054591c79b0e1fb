#include "core/io/csv.h"

#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "core/io/asf_amc_reader.h"
#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/io/temp_file.h"
#include "tests/testing/command_line.h"
#include "tests/testing/eigen_matchers.h"
#include "tests/testing/shared_data.h"

namespace mocap::io {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::MatricesNear;
using ::mocap::testing::ReadWholeFile;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

// Two joints A -> B, two frames, values with at most 6 decimals.
motion::Recording TwoJointTake() {
  motion::Recording take;
  take.skeleton = *skeleton::Skeleton::Create("pair", {"A", "B"}, {skeleton::kNoParent, 0});
  take.nominal_rate_hz = 50.0;
  motion::Frame first = motion::Frame::Zero(2, 0);
  first.positions_m << 1.0, 0.25, -2.5, -1e-9, 0.0, 3.125;  // (1, -2.5, 0) and (0.25, -1e-9, 3.125)
  first.confidence << 1.0, 0.5;
  motion::Frame second = motion::Frame::Zero(2, 20000);
  second.positions_m << 1.000001, 0.0, -2.0, 0.1, 0.0, 0.2;
  second.confidence << 0.0, 1.0;
  take.frames = {first, second};
  return take;
}

TEST(Csv, WritesFixedDecimalsAndTimesFromMicroseconds) {
  // The expected text, by hand: "%.6f" of every value, -1e-9 printed as 0,
  // time 20000 µs as 0.020000 s, positions before confidences.
  const std::string expected =
      "time_s,A_x,A_y,A_z,B_x,B_y,B_z,A_confidence,B_confidence\n"
      "0.000000,1.000000,-2.500000,0.000000,0.250000,0.000000,3.125000,1.000000,0.500000\n"
      "0.020000,1.000001,-2.000000,0.000000,0.000000,0.100000,0.200000,0.000000,1.000000\n";
  EXPECT_EQ(FormatCsv(TwoJointTake()), expected);
  CsvWriteOptions options;
  options.write_confidence = false;
  EXPECT_THAT(FormatCsv(TwoJointTake(), options),
              HasSubstr("time_s,A_x,A_y,A_z,B_x,B_y,B_z\n0.000000,1.000000,-2.500000,0.000000,"
                        "0.250000,0.000000,3.125000\n"));
}

TEST(Csv, RoundTripIsExactAndTheSecondWriteByteIdentical) {
  const motion::Recording take = TwoJointTake();
  const std::string path = TempPath("pair.csv");
  ASSERT_THAT(WriteCsv(path, take), IsOk());
  absl::StatusOr<motion::Recording> again = ReadCsv(path, take.skeleton);
  ASSERT_THAT(again, IsOk());
  ASSERT_EQ(again->frame_count(), 2);
  EXPECT_EQ(again->skeleton.joint_names(), take.skeleton.joint_names());
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(again->frames[k].capture_time_us, take.frames[k].capture_time_us);
    // Values with ≤ 6 decimals come back to the nearest double; -1e-9 as 0.
    EXPECT_TRUE(MatricesNear(again->frames[k].positions_m, take.frames[k].positions_m, 1e-9));
    EXPECT_TRUE(MatricesNear(again->frames[k].confidence, take.frames[k].confidence, 0.0));
  }
  // One interval of 20000 µs: 50 Hz.
  EXPECT_DOUBLE_EQ(again->nominal_rate_hz, 50.0);
  const std::string second_path = TempPath("pair_again.csv");
  ASSERT_THAT(WriteCsv(second_path, *again), IsOk());
  EXPECT_EQ(ReadWholeFile(second_path), ReadWholeFile(path));
}

TEST(Csv, RoundTripsCmuMotionAndInfersCmu21) {
  MOCAP_REQUIRE_SHARED_DATA(asf_path, "cmu/asfamc/02.asf");
  MOCAP_REQUIRE_SHARED_DATA(amc_path, "cmu/asfamc/02_01_walk.amc");
  absl::StatusOr<motion::Recording> walk = ReadAsfAmc(asf_path, amc_path, {});
  ASSERT_THAT(walk, IsOk());
  const std::string path = TempPath("walk.csv");
  ASSERT_THAT(WriteCsv(path, *walk), IsOk());
  absl::StatusOr<motion::Recording> again = ReadCsv(path);  // no skeleton named: inferred
  ASSERT_THAT(again, IsOk());
  EXPECT_EQ(again->skeleton.name(), "cmu21");
  ASSERT_EQ(again->frame_count(), walk->frame_count());
  for (int k = 0; k < walk->frame_count(); ++k) {
    EXPECT_EQ(again->frames[k].capture_time_us, walk->frames[k].capture_time_us);
    // Six decimals: within half a micrometre (plus the parse's rounding).
    EXPECT_TRUE(MatricesNear(again->frames[k].positions_m, walk->frames[k].positions_m, 5.0001e-7));
  }
  // 120 Hz times in µs alternate 8333 and 8334 µs apart; the median is 8333 µs.
  EXPECT_NEAR(again->nominal_rate_hz, 1e6 / 8333.0, 1e-9);
  ASSERT_THAT(WriteCsv(TempPath("walk_again.csv"), *again), IsOk());
  EXPECT_EQ(ReadWholeFile(TempPath("walk_again.csv")), ReadWholeFile(path));
}

// Longer than the writer's 1 MiB pieces: the file is FormatCsv's text
// exactly, whichever way the frames are handed over.
TEST(Csv, WritesLargeRecordingsInPiecesAsFormatCsvWould) {
  const motion::Recording take = TwoJointTake();
  const motion::Recording large = Repeated(take, 30000);
  const std::string expected = FormatCsv(large);
  ASSERT_GT(expected.size(), size_t{2} << 20);
  ASSERT_THAT(WriteCsv(TempPath("large.csv"), large), IsOk());
  EXPECT_EQ(ReadWholeFile(TempPath("large.csv")), expected);
  ASSERT_THAT(WriteCsv(TempPath("large_source.csv"), large.skeleton, large.frame_count(),
                       [&large](int k) -> const motion::Frame& { return large.frames[k]; }),
              IsOk());
  EXPECT_EQ(ReadWholeFile(TempPath("large_source.csv")), expected);
}

TEST(Csv, ReadsColumnsInAnyOrderWithoutConfidence) {
  const std::string path = WriteTempFile(
      "lower6_shuffled.csv",
      "time_s,RightAnkle_z,RightAnkle_y,RightAnkle_x,LeftHip_x,LeftHip_y,LeftHip_z,"
      "LeftKnee_x,LeftKnee_y,LeftKnee_z,LeftAnkle_x,LeftAnkle_y,LeftAnkle_z,RightHip_x,"
      "RightHip_y,RightHip_z,RightKnee_x,RightKnee_y,RightKnee_z,RightKnee_confidence\n"
      "0.5,3,2,1,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,0.25\n");
  absl::StatusOr<motion::Recording> take = ReadCsv(path);
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->skeleton.name(), "lower6");
  ASSERT_EQ(take->frame_count(), 1);
  EXPECT_EQ(take->frames[0].capture_time_us, 500000);
  const int ankle = take->skeleton.FindJoint("RightAnkle");
  EXPECT_TRUE(MatricesNear(take->frames[0].positions_m.col(ankle), Eigen::Vector3d(1, 2, 3), 0.0));
  const int knee = take->skeleton.FindJoint("RightKnee");
  EXPECT_EQ(take->frames[0].confidence[knee], 0.25);
  EXPECT_EQ(take->frames[0].confidence[ankle], 1.0);  // no column: full confidence
  // One frame: no interval, nominal rate 0.
  EXPECT_EQ(take->nominal_rate_hz, 0.0);
}

// A lower6 header and one good row, for the bad-input cases.
std::string Lower6Csv(const std::string& header_tail, const std::string& rows) {
  std::string header = "time_s";
  for (const char* joint :
       {"LeftHip", "LeftKnee", "LeftAnkle", "RightHip", "RightKnee", "RightAnkle"}) {
    header += std::string(",") + joint + "_x," + joint + "_y," + joint + "_z";
  }
  return header + header_tail + "\n" + rows;
}

constexpr char kRow[] = "0,1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18";

TEST(Csv, RejectsBadInputNamingFileAndLine) {
  EXPECT_THAT(ReadCsv(TempPath("nowhere.csv")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("nowhere.csv")));
  EXPECT_THAT(ReadCsv(WriteTempFile("empty.csv", "")),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty.csv: empty file")));
  EXPECT_THAT(ReadCsv(WriteTempFile("header.csv", Lower6Csv("", ""))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("header.csv: no rows after the header")));
  EXPECT_THAT(ReadCsv(WriteTempFile("time.csv", "t,LeftHip_x\n0,1\n")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("time.csv:1: the first column must be 'time_s', got 't'")));
  EXPECT_THAT(ReadCsv(WriteTempFile("column.csv", Lower6Csv(",LeftHip_w", ""))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("column.csv:1: column 'LeftHip_w' is not <Joint>_x")));
  EXPECT_THAT(ReadCsv(WriteTempFile("unknown.csv", Lower6Csv(",Tail_x", ""))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("unknown.csv:1: unknown joint 'Tail'")));
  CsvReadOptions cmu21;
  cmu21.skeleton = "cmu21";
  EXPECT_THAT(ReadCsv(WriteTempFile("wrong_skeleton.csv", Lower6Csv("", kRow)), cmu21),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("unknown joint 'LeftHip' (skeleton cmu21)")));
  // lower6 without RightAnkle_z: inference names the missing column's joint.
  std::string missing = Lower6Csv("", "");
  missing.erase(missing.find(",RightAnkle_z"), std::string(",RightAnkle_z").size());
  EXPECT_THAT(ReadCsv(WriteTempFile("partial.csv", missing)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("partial.csv:1:")));
  CsvReadOptions lower6;
  lower6.skeleton = "lower6";
  EXPECT_THAT(ReadCsv(WriteTempFile("partial6.csv", missing + "0\n"), lower6),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no column 'RightAnkle_z'")));
  EXPECT_THAT(ReadCsv(WriteTempFile("twice.csv", Lower6Csv(",LeftHip_x", ""))),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("column 'LeftHip_x' twice")));
  // A row cut short before the last row is damage, not a cut-off end.
  EXPECT_THAT(ReadCsv(WriteTempFile("short.csv", Lower6Csv("", std::string(kRow) + "\n0.1,1,2\n" +
                                                                   "0.2" + (kRow + 1)))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("short.csv:3: expected 19 fields, got 3")));
  EXPECT_THAT(ReadCsv(WriteTempFile("word.csv", Lower6Csv("",
                                                          "0,1,2,x,4,5,6,7,8,9,10,11,12,13,"
                                                          "14,15,16,17,18"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("word.csv:2: 'x' is not a number (LeftHip_z)")));
  EXPECT_THAT(ReadCsv(WriteTempFile("inf.csv", Lower6Csv("",
                                                         "0,inf,2,3,4,5,6,7,8,9,10,11,12,13,"
                                                         "14,15,16,17,18"))),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'inf' is not a number")));
  EXPECT_THAT(ReadCsv(WriteTempFile("conf.csv",
                                    Lower6Csv(",LeftHip_confidence", std::string(kRow) + ",1.5"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("conf.csv:2: confidence 1.5 of 'LeftHip' is outside [0, 1]")));
  EXPECT_THAT(ReadCsv(WriteTempFile("back.csv", Lower6Csv("", std::string(kRow) + "\n" + kRow))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("back.csv:3: time 0 s does not increase")));
  CsvReadOptions unknown;
  unknown.skeleton = "octopus";
  EXPECT_THAT(unknown.Validate(), StatusIs(absl::StatusCode::kInvalidArgument,
                                           HasSubstr("unknown skeleton 'octopus'")));
  EXPECT_THAT(WriteCsv(TempPath("no_such_dir/x.csv"), TwoJointTake()),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no_such_dir/x.csv")));
}

TEST(Csv, BlankAndNanCellsAndAbsentColumnsAreMissingJoints) {
  // LeftAnkle and RightAnkle have no columns; LeftKnee is blank in row 1,
  // RightHip nan in row 2; the header is a subset of lower6 only.
  const std::string path = WriteTempFile(
      "subset.csv",
      "time_s,LeftHip_x,LeftHip_y,LeftHip_z,LeftKnee_x,LeftKnee_y,LeftKnee_z,RightHip_x,"
      "RightHip_y,RightHip_z,RightKnee_x,RightKnee_y,RightKnee_z\n"
      "0.0,0,1,0,0,0.5,0,,,,0.2,0.5,0\n"
      "0.1,0,1,0,,0.5,0,NaN,1,0,0.2,0.5,0\n");
  absl::StatusOr<motion::Recording> take = ReadCsv(path);
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->skeleton.name(), "lower6");
  ASSERT_EQ(take->frame_count(), 2);
  const skeleton::Skeleton& s = take->skeleton;
  for (const char* absent : {"LeftAnkle", "RightAnkle"}) {
    for (const motion::Frame& frame : take->frames) {
      EXPECT_EQ(frame.confidence[s.FindJoint(absent)], 0.0) << absent;
      EXPECT_TRUE(frame.positions_m.col(s.FindJoint(absent)).array().isNaN().all()) << absent;
    }
  }
  EXPECT_EQ(take->frames[0].confidence[s.FindJoint("RightHip")], 0.0);  // blank cells
  EXPECT_EQ(take->frames[1].confidence[s.FindJoint("LeftKnee")], 0.0);  // one blank cell
  EXPECT_EQ(take->frames[1].confidence[s.FindJoint("RightHip")], 0.0);  // NaN
  EXPECT_EQ(take->frames[0].confidence[s.FindJoint("LeftKnee")], 1.0);
  EXPECT_TRUE(MatricesNear(take->frames[1].positions_m.col(s.FindJoint("RightKnee")),
                           Eigen::Vector3d(0.2, 0.5, 0), 0.0));
}

TEST(Csv, UnitsScaleAndAJointMapRenamesColumns) {
  const std::string map =
      WriteTempFile("map.csv", "column_name,joint\nlhip,LeftHip\nlknee,LeftKnee\n");
  absl::StatusOr<ColumnMap> joint_map = ColumnMap::Read(map);
  ASSERT_THAT(joint_map, IsOk());
  CsvReadOptions options;
  options.scale_to_m = 0.001;  // millimetres
  options.joint_map = *joint_map;
  const std::string path = WriteTempFile(
      "mm.csv",
      "time_s,lhip_x,lhip_y,lhip_z,lknee_x,lknee_y,lknee_z,marker9_x,marker9_y,marker9_z\n"
      "0.0,0,1000,0,0,550,20,1,2,3\n");
  absl::StatusOr<motion::Recording> take = ReadCsv(path, options);
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->skeleton.name(), "lower6");  // the smallest built-in with LeftHip, LeftKnee
  const int knee = take->skeleton.FindJoint("LeftKnee");
  EXPECT_TRUE(
      MatricesNear(take->frames[0].positions_m.col(knee), Eigen::Vector3d(0, 0.55, 0.02), 1e-15));
  // The unmapped marker9 columns are ignored, with a warning naming them.
  ASSERT_EQ(take->warnings.size(), 1u);
  EXPECT_THAT(take->warnings[0], HasSubstr("mm.csv:1: ignored 3 column(s)"));
  EXPECT_THAT(take->warnings[0], HasSubstr("marker9_x"));

  // A map naming a joint no built-in has: its file and line.
  absl::StatusOr<ColumnMap> bad =
      ColumnMap::Parse("bad_map.csv", "lhip,LeftHip\nlknee,LeftKneee\n");
  ASSERT_THAT(bad, IsOk());
  options.joint_map = *bad;
  EXPECT_THAT(ReadCsv(path, options),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("bad_map.csv:2: joint 'LeftKneee' is not a joint of any")));
  options.skeleton = "lower6";
  EXPECT_THAT(ReadCsv(path, options),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("bad_map.csv:2: joint 'LeftKneee' is not a joint of lower6")));
}

TEST(Csv, ACutOffLastRowIsDroppedWithAWarningNamingFileAndLine) {
  const std::string path = WriteTempFile(
      "cut.csv", Lower6Csv("", std::string(kRow) + "\n0.1" + (kRow + 1) + "\n0.2,1,2"));
  absl::StatusOr<motion::Recording> take = ReadCsv(path);
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->frame_count(), 2);
  ASSERT_EQ(take->warnings.size(), 1u);
  EXPECT_THAT(take->warnings[0], HasSubstr("cut.csv:4: the last frame is cut off (3 of 19"));
}

TEST(WriteTable, WritesTimeThenColumns) {
  Eigen::MatrixXd degrees(2, 2);
  degrees << 12.5, -3.0, 0.0000004, std::numeric_limits<double>::quiet_NaN();
  const std::string path = TempPath("angles.csv");
  ASSERT_THAT(
      WriteTable(path, {"left_knee_flexion", "right_knee_flexion"}, {0.0, 0.008333}, degrees),
      IsOk());
  // "%.6f" rounds 4e-7 to 0.000000; an undefined angle is "nan".
  EXPECT_EQ(ReadWholeFile(path),
            "time_s,left_knee_flexion,right_knee_flexion\n"
            "0.000000,12.500000,-3.000000\n"
            "0.008333,0.000000,nan\n");
  EXPECT_THAT(WriteTable(path, {"a"}, {0.0, 1.0}, degrees),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("expected 2 times x 1")));
  EXPECT_THAT(WriteTable(path, {"a,b", "c"}, {0.0, 1.0}, degrees),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'a,b' holds a separator")));
}

// Every prefix of a valid file is either still valid or INVALID_ARGUMENT.
TEST(Csv, EveryTruncationIsAnErrorOrValidNeverACrash) {
  const std::string text = FormatCsv(TwoJointTake());
  const skeleton::Skeleton pair = TwoJointTake().skeleton;
  for (size_t length = 0; length < text.size(); ++length) {
    const std::string path = WriteTempFile("prefix.csv", text.substr(0, length));
    absl::StatusOr<motion::Recording> take = ReadCsv(path, pair);
    if (!take.ok()) {
      EXPECT_EQ(take.status().code(), absl::StatusCode::kInvalidArgument) << length;
    }
    absl::StatusOr<motion::Recording> inferred = ReadCsv(path);  // no built-in has A and B
    EXPECT_EQ(inferred.status().code(), absl::StatusCode::kInvalidArgument) << length;
  }
}

}  // namespace
}  // namespace mocap::io
