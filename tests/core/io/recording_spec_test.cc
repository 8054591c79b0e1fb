#include "core/io/recording_spec.h"

#include <string>

#include "core/io/csv.h"
#include "core/skeleton/builtin.h"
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

TEST(LoadRecording, SyntheticGivesTheWalk) {
  absl::StatusOr<motion::Recording> walk = LoadRecording("synthetic");
  ASSERT_THAT(walk, IsOk());
  EXPECT_EQ(walk->skeleton.name(), "cmu21");
  EXPECT_EQ(walk->frame_count(), 1200);  // WalkOptions defaults: 10 s at 120 Hz
  LoadOptions options;
  options.skeleton = "lower6";
  absl::StatusOr<motion::Recording> short_walk = LoadRecording("synthetic:2.5", options);
  ASSERT_THAT(short_walk, IsOk());
  EXPECT_EQ(short_walk->skeleton.name(), "lower6");
  EXPECT_EQ(short_walk->frame_count(), 300);  // 2.5 s · 120 Hz
  // The seed reaches the walk: another seed, another walker.
  options.seed = 2;
  absl::StatusOr<motion::Recording> other = LoadRecording("synthetic:2.5", options);
  ASSERT_THAT(other, IsOk());
  EXPECT_FALSE(MatricesNear(other->frames[0].positions_m, short_walk->frames[0].positions_m, 1e-6));
}

TEST(LoadRecording, DispatchesOnTheExtension) {
  // CSV, any case of the extension.
  motion::Recording take;
  take.skeleton = *skeleton::BuiltIn("lower6");
  take.frames = {motion::Frame::Zero(6, 0), motion::Frame::Zero(6, 10000)};
  take.frames[1].positions_m(1, 2) = 0.5;
  const std::string csv = TempPath("spec.CSV");
  ASSERT_THAT(WriteCsv(csv, take), IsOk());
  absl::StatusOr<motion::Recording> from_csv = LoadRecording(csv);
  ASSERT_THAT(from_csv, IsOk());
  EXPECT_EQ(from_csv->skeleton.name(), "lower6");
  EXPECT_TRUE(MatricesNear(from_csv->frames[1].positions_m, take.frames[1].positions_m, 0.0));
  LoadOptions cmu21;
  cmu21.skeleton = "cmu21";  // the CSV's skeleton option reaches ReadCsv
  EXPECT_THAT(LoadRecording(csv, cmu21),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("skeleton cmu21")));

  // Kinect TSV.
  const std::string tsv =
      WriteTempFile("spec.tsv", "Timestamp\tHead_X\tHead_Y\tHead_Z\n0.0\t1\t2\t3\n0.06\t1\t2\t3\n");
  absl::StatusOr<motion::Recording> from_tsv = LoadRecording(tsv);
  ASSERT_THAT(from_tsv, IsOk());
  EXPECT_EQ(from_tsv->skeleton.name(), "kinect_v2");

  // BVH: to_cmu21 = false keeps the file's joints; true maps (and these names do not map).
  const std::string bvh =
      WriteTempFile("spec.bvh",
                    "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 1 Zrotation\n"
                    " End Site\n {\n  OFFSET 0 1 0\n }\n}\n"
                    "MOTION\nFrames: 2\nFrame Time: 0.1\n0\n90\n");
  LoadOptions full;
  full.to_cmu21 = false;
  full.bvh_skip_frames = 1;
  absl::StatusOr<motion::Recording> from_bvh = LoadRecording(bvh, full);
  ASSERT_THAT(from_bvh, IsOk());
  EXPECT_EQ(from_bvh->skeleton.joint_count(), 2);
  ASSERT_EQ(from_bvh->frame_count(), 1);  // the first frame skipped
  // Zrotation 90 turns the End Site offset ŷ to -x̂, in CMU units (0.056444 m).
  EXPECT_TRUE(MatricesNear(from_bvh->frames[0].positions_m.col(1),
                           Eigen::Vector3d(-0.0254 / 0.45, 0, 0), 1e-12));
  EXPECT_THAT(LoadRecording(bvh),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("cannot map to cmu21")));
}

TEST(LoadRecording, ReadsAsfPlusAmc) {
  MOCAP_REQUIRE_SHARED_DATA(asf, "cmu/asfamc/02.asf");
  MOCAP_REQUIRE_SHARED_DATA(amc, "cmu/asfamc/02_01_walk.amc");
  absl::StatusOr<motion::Recording> walk = LoadRecording(asf + "+" + amc);
  ASSERT_THAT(walk, IsOk());
  EXPECT_EQ(walk->skeleton.name(), "cmu21");
  EXPECT_EQ(walk->frame_count(), 343);
  EXPECT_DOUBLE_EQ(walk->nominal_rate_hz, 120.0);
  LoadOptions options;
  options.to_cmu21 = false;
  options.amc_rate_hz = 60.0;
  absl::StatusOr<motion::Recording> full = LoadRecording(asf + "+" + amc, options);
  ASSERT_THAT(full, IsOk());
  EXPECT_EQ(full->skeleton.joint_count(), 31);        // root + 30 bones
  EXPECT_EQ(full->frames[1].capture_time_us, 16667);  // 1 / 60 s
}

TEST(LoadRecording, RejectsMalformedSpecsExplainingTheForms) {
  const auto bad = [](const std::string& problem) {
    return StatusIs(absl::StatusCode::kInvalidArgument,
                    ::testing::AllOf(HasSubstr(problem), HasSubstr("SKELETON.asf+MOTION.amc"),
                                     HasSubstr("synthetic:SECONDS")));
  };
  EXPECT_THAT(LoadRecording(""), bad("empty"));
  EXPECT_THAT(LoadRecording("walk.xyz"), bad("unknown form"));
  EXPECT_THAT(LoadRecording("02_01.amc"), bad("needs its skeleton"));
  EXPECT_THAT(LoadRecording("02.asf"), bad("needs its motion"));
  EXPECT_THAT(LoadRecording("02.asf+02_01.bvh"), bad("goes with an AMC"));
  EXPECT_THAT(LoadRecording("synthetic:abc"), bad("'abc' is not a duration"));
  EXPECT_THAT(LoadRecording("synthetic:-1"), bad("'-1' is not a duration"));
  EXPECT_THAT(LoadRecording("synthetic:"), bad("is not a duration"));
  EXPECT_THAT(LoadRecording(TempPath("absent.bvh")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("absent.bvh")));
  EXPECT_THAT(LoadRecording(TempPath("absent.asf") + "+" + TempPath("absent.amc")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("absent.asf")));
  LoadOptions options;
  options.amc_rate_hz = -1.0;
  EXPECT_THAT(LoadRecording("synthetic", options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("amc_rate_hz")));
  options = {};
  options.bvh_skip_frames = -1;
  EXPECT_THAT(options.Validate(),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("bvh_skip_frames")));
  options = {};
  options.skeleton = "kinect_v2";  // the walk has cmu21 and lower6 only
  EXPECT_THAT(LoadRecording("synthetic:1", options),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("skeleton")));
}

// A lower6 CSV of two frames whose thighs are 0.45 units long.
std::string Lower6Walk(double thigh) {
  motion::Recording take;
  take.skeleton = *skeleton::BuiltIn("lower6");
  for (int k = 0; k < 2; ++k) {
    motion::Frame frame = motion::Frame::Zero(6, 10000 * k);
    const auto at = [&](const char* joint, double x, double y) {
      frame.positions_m.col(take.skeleton.FindJoint(joint)) = Eigen::Vector3d(x, y, 0.0);
    };
    at("LeftHip", -0.1 * thigh / 0.45, thigh * 2);
    at("RightHip", 0.1 * thigh / 0.45, thigh * 2);
    at("LeftKnee", -0.1 * thigh / 0.45, thigh);
    at("RightKnee", 0.1 * thigh / 0.45, thigh);
    at("LeftAnkle", -0.1 * thigh / 0.45, 0.0);
    at("RightAnkle", 0.1 * thigh / 0.45, 0.0);
    take.frames.push_back(frame);
  }
  return FormatCsv(take);
}

TEST(LoadRecording, RefusesUnitsThatMakeAFemurFortyMetresLong) {
  // The file holds millimetres (450 mm thighs) but is read as metres.
  const std::string mm = WriteTempFile("mm_as_m.csv", Lower6Walk(450.0));
  EXPECT_THAT(LoadRecording(mm),
              StatusIs(absl::StatusCode::kInvalidArgument,
                       HasSubstr("mm_as_m.csv: bone 'LeftHip-LeftKnee' is 450 m long")));
  EXPECT_THAT(LoadRecording(mm), StatusIs(absl::StatusCode::kInvalidArgument,
                                          HasSubstr("the units look wrong (--units m|cm|mm)")));
  LoadOptions millimetres;
  millimetres.units = "mm";
  absl::StatusOr<motion::Recording> take = LoadRecording(mm, millimetres);
  ASSERT_THAT(take, IsOk());
  const skeleton::Skeleton& s = take->skeleton;
  EXPECT_NEAR((take->frames[0].positions_m.col(s.FindJoint("LeftKnee")) -
               take->frames[0].positions_m.col(s.FindJoint("LeftHip")))
                  .norm(),
              0.45, 1e-9);
  // Metres read as millimetres: every bone under a millimetre.
  const std::string m = WriteTempFile("m_as_mm.csv", Lower6Walk(0.45));
  EXPECT_THAT(LoadRecording(m, millimetres),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("the longest bone is")));
  LoadOptions feet;
  feet.units = "ft";
  EXPECT_THAT(LoadRecording(m, feet),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("unknown units 'ft'")));
}

TEST(LoadRecording, ReadsTrcAndAppliesAJointMapFile) {
  const std::string trc = WriteTempFile(
      "spec.TRC",
      "PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n"
      "30\t30\t2\t2\tcm\nFrame#\tTime\tlk\t\t\tla\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"
      "1\t0\t0\t45\t0\t0\t0\t0\n2\t0.033333\t0\t45\t1\t0\t0\t1\n");
  LoadOptions options;
  options.joint_map = WriteTempFile("lk.csv", "lk,LeftKnee\nla,LeftAnkle\n");
  absl::StatusOr<motion::Recording> take = LoadRecording(trc, options);
  ASSERT_THAT(take, IsOk());
  EXPECT_EQ(take->skeleton.name(), "lower6");
  EXPECT_NEAR(take->frames[0].positions_m(1, take->skeleton.FindJoint("LeftKnee")), 0.45, 1e-12);
  options.joint_map = TempPath("no_such_map.csv");
  EXPECT_THAT(LoadRecording(trc, options),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("no_such_map.csv")));
}

}  // namespace
}  // namespace mocap::io
