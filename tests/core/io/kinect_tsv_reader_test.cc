#include "core/io/kinect_tsv_reader.h"

#include <algorithm>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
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

TEST(KinectTsvReader, LoadsTheKrajjatSequenceWithItsOwnTimestamps) {
  MOCAP_REQUIRE_SHARED_DATA(path, "kinect/kinect_v2_krajjat_sequence.tsv");
  absl::StatusOr<motion::Recording> take = ReadKinectTsv(path);
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->skeleton.name(), "kinect_v2");
  ASSERT_EQ(take->frame_count(), 1100);  // README: 1100 frames over 67.9 s
  EXPECT_NEAR(take->duration_s(), 67.9, 0.05);
  // The file's first rows: Timestamp 0.0 and 0.0638380999999999 s, Head 0.0850157
  // 0.6727549 2.262217.
  EXPECT_EQ(take->frames[0].capture_time_us, 0);
  EXPECT_EQ(take->frames[1].capture_time_us, 63838);
  const int head = take->skeleton.FindJoint("Head");
  EXPECT_TRUE(MatricesNear(take->frames[0].positions_m.col(head),
                           Eigen::Vector3d(0.0850157, 0.6727549, 2.262217), 0.0));
  // Irregular sampling; the median interval, sorted here independently, is about 60 ms.
  std::vector<int64_t> intervals_us;
  for (int k = 1; k < take->frame_count(); ++k) {
    intervals_us.push_back(take->frames[k].capture_time_us - take->frames[k - 1].capture_time_us);
  }
  std::sort(intervals_us.begin(), intervals_us.end());
  EXPECT_LT(intervals_us.front() + 5000, intervals_us.back());  // not a uniform clock
  ASSERT_EQ(intervals_us.size(), 1099u);
  const double median_s = static_cast<double>(intervals_us[549]) * 1e-6;  // the middle of 1099
  EXPECT_NEAR(median_s, 0.060, 0.001);  // README: median Δt 0.060 s
  EXPECT_NEAR(take->nominal_rate_hz, 1.0 / median_s, 1e-9);
  RecordProperty("median_dt_s", absl::StrFormat("%.6g", median_s));
}

TEST(KinectTsvReader, PutsAbsentJointsAtTheirParentWithConfidenceZero) {
  MOCAP_REQUIRE_SHARED_DATA(path, "kinect/kinect_v2_krajjat_sequence.tsv");
  absl::StatusOr<motion::Recording> take = ReadKinectTsv(path);
  ASSERT_THAT(take, IsOk());
  const skeleton::Skeleton& s = take->skeleton;
  // kinect_v2: HandTipLeft's parent is HandLeft, ThumbLeft's WristLeft (and right alike).
  const struct {
    const char* absent;
    const char* at;
  } kAbsent[] = {{"HandTipLeft", "HandLeft"},
                 {"ThumbLeft", "WristLeft"},
                 {"HandTipRight", "HandRight"},
                 {"ThumbRight", "WristRight"}};
  for (const motion::Frame& frame : take->frames) {
    for (const auto& joint : kAbsent) {
      const int j = s.FindJoint(joint.absent);
      EXPECT_EQ(frame.confidence[j], 0.0);
      EXPECT_TRUE(MatricesNear(frame.positions_m.col(j),
                               frame.positions_m.col(s.FindJoint(joint.at)), 0.0));
    }
    EXPECT_EQ(frame.confidence.sum(), 21.0);  // the 21 joints the file has
    EXPECT_TRUE(frame.positions_m.allFinite());
  }
}

// Metadata, a header of three joints (Head, Neck, SpineBase) and two rows.
std::string SmallTsv(const std::string& header_tail, const std::string& rows) {
  return "FrameID\t1\nsystem\tkinect\n"
         "Timestamp\tHead_X\tHead_Y\tHead_Z\tNeck_X\tNeck_Y\tNeck_Z\tSpineBase_X\tSpineBase_Y\t"
         "SpineBase_Z" +
         header_tail + "\n" + rows;
}

constexpr char kRows[] = "0.0\t1\t2\t3\t4\t5\t6\t7\t8\t9\n0.05\t1\t2\t3\t4\t5\t6\t7\t8\t9\n";

TEST(KinectTsvReader, ReadsASmallFile) {
  absl::StatusOr<motion::Recording> take =
      ReadKinectTsv(WriteTempFile("small.tsv", SmallTsv("", kRows)));
  ASSERT_THAT(take, IsOk());
  ASSERT_EQ(take->frame_count(), 2);
  EXPECT_EQ(take->frames[1].capture_time_us, 50000);
  EXPECT_DOUBLE_EQ(take->nominal_rate_hz, 20.0);  // 1 / 0.05 s
  const skeleton::Skeleton& s = take->skeleton;
  EXPECT_TRUE(MatricesNear(take->frames[0].positions_m.col(s.FindJoint("Neck")),
                           Eigen::Vector3d(4, 5, 6), 0.0));
  // SpineMid is absent: at its parent SpineBase; the root is present.
  EXPECT_TRUE(MatricesNear(take->frames[0].positions_m.col(s.FindJoint("SpineMid")),
                           Eigen::Vector3d(7, 8, 9), 0.0));
  EXPECT_EQ(take->frames[0].confidence.sum(), 3.0);
}

TEST(KinectTsvReader, RejectsBadInputNamingFileAndLine) {
  EXPECT_THAT(ReadKinectTsv(TempPath("gone.tsv")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("gone.tsv")));
  EXPECT_THAT(ReadKinectTsv(WriteTempFile("empty.tsv", "")),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("empty.tsv: empty file")));
  EXPECT_THAT(ReadKinectTsv(WriteTempFile("meta.tsv", "FrameID\t1\nsystem\tkinect\n")),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("no header line")));
  EXPECT_THAT(ReadKinectTsv(WriteTempFile("rows.tsv", SmallTsv("", ""))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("rows.tsv:3: no rows after the Timestamp header")));
  EXPECT_THAT(
      ReadKinectTsv(WriteTempFile("tail.tsv", SmallTsv("\tTail_X", kRows))),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("tail.tsv:3: unknown joint 'Tail'")));
  EXPECT_THAT(ReadKinectTsv(WriteTempFile("axis.tsv", SmallTsv("\tKneeLeft_W", kRows))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("column 'KneeLeft_W' is not <Joint>_X")));
  EXPECT_THAT(ReadKinectTsv(WriteTempFile("partial.tsv", SmallTsv("\tKneeLeft_X", kRows))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("joint 'KneeLeft' lacks one of its _X, _Y, _Z columns")));
  // A row cut short with rows after it: damage, not a cut-off end.
  EXPECT_THAT(ReadKinectTsv(WriteTempFile("cut.tsv", SmallTsv("",
                                                              "0.0\t1\t2\t3\t4\t5\t6\t7\t8\t9\n"
                                                              "0.05\t1\t2\n"
                                                              "0.1\t1\t2\t3\t4\t5\t6\t7\t8\t9\n"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("cut.tsv:5: expected 10 fields, got 3")));
  EXPECT_THAT(
      ReadKinectTsv(WriteTempFile("word.tsv", SmallTsv("", "0.0\t1\t2\t3\t4\tfive\t6\t7\t8\t9\n"))),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("word.tsv:4: 'five' is not a number (Neck_Y)")));
  EXPECT_THAT(
      ReadKinectTsv(WriteTempFile("inf.tsv", SmallTsv("", "0.0\t1\t2\t3\t4\tinf\t6\t7\t8\t9\n"))),
      StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'inf' is not a number")));
  EXPECT_THAT(
      ReadKinectTsv(WriteTempFile("back.tsv", SmallTsv("",
                                                       "0.1\t1\t2\t3\t4\t5\t6\t7\t8\t9\n"
                                                       "0.05\t1\t2\t3\t4\t5\t6\t7\t8\t9\n"))),
      StatusIs(absl::StatusCode::kInvalidArgument,
               HasSubstr("back.tsv:5: Timestamp 0.05 s does not increase")));
}

TEST(KinectTsvReader, KeepsTheCompleteFramesBeforeACutOffLastRow) {
  absl::StatusOr<motion::Recording> take = ReadKinectTsv(
      WriteTempFile("cut_end.tsv", SmallTsv("", "0.0\t1\t2\t3\t4\t5\t6\t7\t8\t9\n0.05\t1\t2")));
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->frame_count(), 1);
  ASSERT_EQ(take->warnings.size(), 1u);
  EXPECT_THAT(take->warnings[0],
              HasSubstr("cut_end.tsv:5: the last frame is cut off (3 of 10 fields); kept the 1"));
}

// Every prefix of a valid file is either still valid or INVALID_ARGUMENT.
TEST(KinectTsvReader, EveryTruncationIsAnErrorOrValidNeverACrash) {
  const std::string text = SmallTsv("", kRows);
  for (size_t length = 0; length < text.size(); ++length) {
    absl::StatusOr<motion::Recording> take =
        ReadKinectTsv(WriteTempFile("prefix.tsv", text.substr(0, length)));
    if (!take.ok()) {
      EXPECT_EQ(take.status().code(), absl::StatusCode::kInvalidArgument) << length;
    }
  }
}

}  // namespace
}  // namespace mocap::io
