#include "core/io/azure_kinect_json_reader.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "core/io/json_value.h"
#include "core/io/recording_spec.h"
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

// One body as the offline processor writes it: 32 joints, joint j at
// (10·j, 1000 + j, 2000) mm, confidence levels cycling 0, 1, 2, 3.
std::string Body(int id, double x_offset_mm) {
  std::string positions, levels;
  for (int j = 0; j < 32; ++j) {
    absl::StrAppend(&positions, j ? ", " : "", "[", 10 * j + x_offset_mm, ", ", 1000 + j,
                    ", 2000.0]");
    absl::StrAppend(&levels, j ? ", " : "", j % 4);
  }
  return absl::StrCat("{\"body_id\": ", id, ", \"confidence_level\": [", levels,
                      "], \"joint_orientations\": [], \"joint_positions\": [", positions, "]}");
}

std::string Frame(int64_t time_us, const std::string& bodies) {
  return absl::StrCat("{\"bodies\": [", bodies, "], \"frame_id\": 0, \"num_bodies\": 1, ",
                      "\"timestamp_usec\": ", time_us, "}");
}

std::string Document(const std::string& frames) {
  return absl::StrCat(
      "{\"k4abt_sdk_version\": \"1.1.2\",\n\"frames\": [\n", frames,
      "\n],\n\"joint_names\": [\"PELVIS\"",
      [] {
        std::string rest;
        for (int j = 1; j < 32; ++j) absl::StrAppend(&rest, ", \"J", j, "\"");
        return rest;
      }(),
      "]}\n");
}

TEST(AzureKinectJsonReader, ReadsPositionsInMillimetresAndMapsConfidenceLevels) {
  const std::string path = WriteTempFile(
      "azure.json", Document(absl::StrCat(Frame(366666, Body(1, 0)), ",\n",
                                          Frame(400000, Body(1, 5) + ", " + Body(2, 0)))));
  absl::StatusOr<motion::Recording> take = ReadAzureKinectJson(path);
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->skeleton.name(), "azure_kinect");
  ASSERT_EQ(take->frame_count(), 2);
  EXPECT_EQ(take->frames[0].capture_time_us, 366666);
  EXPECT_EQ(take->frames[1].capture_time_us, 400000);
  // Joint 5 (level 1, LOW): (50, 1005, 2000) mm -> (0.05, -1.005, -2.0) m, confidence 0.5.
  EXPECT_TRUE(
      MatricesNear(take->frames[0].positions_m.col(5), Eigen::Vector3d(0.05, -1.005, -2.0), 1e-12));
  EXPECT_EQ(take->frames[0].confidence[5], 0.5);
  EXPECT_EQ(take->frames[0].confidence[6], 1.0);  // MEDIUM
  EXPECT_EQ(take->frames[0].confidence[7], 1.0);  // HIGH
  EXPECT_EQ(take->frames[0].confidence[4], 0.0);  // NONE: missing
  EXPECT_TRUE(take->frames[0].positions_m.col(4).array().isNaN().all());
  // The first body (id 1) is read; frame 2's x offset of 5 mm is body 1's.
  EXPECT_NEAR(take->frames[1].positions_m(0, 1), 0.015, 1e-12);
  ASSERT_EQ(take->warnings.size(), 1u);
  EXPECT_THAT(take->warnings[0], HasSubstr("read body_id 1; the file also has 2"));

  AzureKinectJsonOptions second;
  second.body_id = 2;
  absl::StatusOr<motion::Recording> body2 = ReadAzureKinectJson(path, second);
  ASSERT_THAT(body2, IsOk());
  // Frame 1 has no body 2: every joint missing there.
  EXPECT_TRUE((body2->frames[0].confidence.array() == 0.0).all());
  EXPECT_NEAR(body2->frames[1].positions_m(0, 1), 0.010, 1e-12);
  EXPECT_TRUE(body2->warnings.empty());  // chosen, so nothing to warn about
  // Through LoadRecording, with --body_id.
  LoadOptions load;
  load.body_id = 2;
  absl::StatusOr<motion::Recording> loaded = LoadRecording(path, load);
  ASSERT_THAT(loaded, IsOk());
  EXPECT_EQ(loaded->skeleton.name(), "azure_kinect");
}

TEST(AzureKinectJsonReader, RejectsBadInputNamingFileAndLine) {
  EXPECT_THAT(ReadAzureKinectJson(TempPath("none.json")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("none.json")));
  EXPECT_THAT(ReadAzureKinectJson(WriteTempFile("noframes.json", "{\"bodies\": []}")),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("noframes.json: no \"frames\" array")));
  EXPECT_THAT(ReadAzureKinectJson(WriteTempFile("broken.json", "{\"frames\": [\n{\"bodies\": [}")),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("broken.json:2:")));
  EXPECT_THAT(ReadAzureKinectJson(WriteTempFile("time.json", Document("{\"bodies\": []}"))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("time.json:3: a frame without a numeric \"timestamp_usec\"")));
  EXPECT_THAT(ReadAzureKinectJson(WriteTempFile(
                  "back.json", Document(Frame(5, Body(1, 0)) + ",\n" + Frame(5, Body(1, 0))))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("back.json:4: timestamp_usec 5 does not increase")));
  std::string short_body = Body(1, 0);
  short_body.replace(short_body.rfind(", ["), std::string::npos, "]}");
  EXPECT_THAT(ReadAzureKinectJson(WriteTempFile("joints.json", Document(Frame(0, short_body)))),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("\"joint_positions\" must hold 32 [x, y, z]")));
  AzureKinectJsonOptions absent;
  absent.body_id = 7;
  EXPECT_THAT(ReadAzureKinectJson(WriteTempFile("id.json", Document(Frame(0, Body(1, 0)))), absent),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("id.json: no frame has body_id 7 (ids: 1)")));
}

TEST(JsonValue, ParsesTheGrammarAndNamesTheLineOfAnError) {
  absl::StatusOr<JsonValue> doc =
      ParseJson("{\"a\": [1, -2.5e3, true, null],\n \"s\": \"x\\u00e9\\n\\\"\"}", "t.json");
  ASSERT_THAT(doc, IsOk());
  ASSERT_NE(doc->Find("a"), nullptr);
  ASSERT_EQ(doc->Find("a")->items().size(), 4u);
  EXPECT_EQ(doc->Find("a")->items()[1].number(), -2500.0);
  EXPECT_EQ(doc->Find("s")->string(), "x\xC3\xA9\n\"");
  EXPECT_EQ(doc->Find("s")->line(), 2);
  EXPECT_EQ(doc->Find("missing"), nullptr);
  EXPECT_THAT(ParseJson("[1,\n2,]", "t.json"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("t.json:2: unexpected")));
  EXPECT_THAT(ParseJson("[1e999]", "t.json"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("not a finite number")));
  EXPECT_THAT(ParseJson(std::string(100, '['), "t.json"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("deeper than 64")));
  EXPECT_THAT(ParseJson("{} x", "t.json"),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("text after")));
}

// Every prefix of a document is an error or a value, never a crash.
TEST(JsonValue, EveryTruncationIsAnErrorNeverACrash) {
  const std::string text = Document(Frame(0, Body(1, 0)));
  for (size_t length = 0; length < text.size(); length += 7) {
    absl::StatusOr<JsonValue> doc = ParseJson(text.substr(0, length), "p.json");
    EXPECT_FALSE(doc.ok()) << length;
  }
}

}  // namespace
}  // namespace mocap::io
