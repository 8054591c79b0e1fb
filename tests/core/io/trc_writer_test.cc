#include "core/io/trc_writer.h"

#include <fstream>
#include <sstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/io/temp_file.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::io {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;

motion::Recording TwoMarkers() {
  motion::Recording take;
  take.skeleton = *skeleton::Skeleton::Create("pair", {"Hip", "Knee"}, {skeleton::kNoParent, 0});
  take.nominal_rate_hz = 30.0;
  motion::Frame first = motion::Frame::Zero(2, 0);
  first.positions_m << 0.1, 0.15, 0.9, 0.5, -0.2,
      -0.25;  // Hip (0.1, 0.9, -0.2), Knee (0.15, 0.5, -0.25)
  motion::Frame second = motion::Frame::Zero(2, 33333);
  second.positions_m << 0.2, 0.25, 0.9, 0.5, -0.2, -0.25;
  take.frames = {first, second};
  return take;
}

TEST(TrcWriter, WritesTheOpenSimHeaderAndRows) {
  // The layout of OpenSim's marker files (.trc): three header lines, marker
  // names each over its three columns, X1 Y1 Z1 ..., a blank line, then
  // "Frame#  Time  coordinates" from frame 1; tab-separated.
  const std::string expected =
      "PathFileType\t4\t(X/Y/Z)\tpair.trc\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
      "OrigNumFrames\n"
      "30.000000\t30.000000\t2\t2\tm\t30.000000\t1\t2\n"
      "Frame#\tTime\tHip\t\t\tKnee\t\t\n"
      "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
      "\n"
      "1\t0.000000\t0.100000\t0.900000\t-0.200000\t0.150000\t0.500000\t-0.250000\n"
      "2\t0.033333\t0.200000\t0.900000\t-0.200000\t0.250000\t0.500000\t-0.250000\n";
  EXPECT_EQ(FormatTrc(TwoMarkers(), "pair.trc"), expected);
  const std::string path = TempPath("pair.trc");
  ASSERT_THAT(WriteTrc(path, TwoMarkers()), IsOk());
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), expected);  // the PathFileType line names the file, not its folder
  EXPECT_THAT(WriteTrc(TempPath("absent_dir/pair.trc"), TwoMarkers()),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("absent_dir/pair.trc")));
}

TEST(TrcWriter, WritesLargeRecordingsInPiecesAsFormatTrcWould) {
  const motion::Recording pair = TwoMarkers();
  const motion::Recording large = Repeated(pair, 40000);
  const std::string path = TempPath("large.trc");
  const std::string expected = FormatTrc(large, "large.trc");
  ASSERT_GT(expected.size(), size_t{2} << 20);  // more than one of the writer's 1 MiB pieces
  ASSERT_THAT(WriteTrc(path, large.skeleton, large.nominal_rate_hz, large.frame_count(),
                       [&large](int k) -> const motion::Frame& { return large.frames[k]; }),
              IsOk());
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), expected);
}

}  // namespace
}  // namespace mocap::io
