#include "core/io/mot_writer.h"

#include <fstream>
#include <limits>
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

TEST(MotWriter, WritesTheOpenSimStorageHeaderAndRows) {
  Eigen::MatrixXd degrees(2, 2);
  degrees << 30.0, -5.25, 29.5, std::numeric_limits<double>::quiet_NaN();
  // OpenSim Storage: name, version=1, nRows, nColumns (time included),
  // inDegrees=yes, endheader, then the labels and rows, tab-separated.
  const std::string expected =
      "knee\n"
      "version=1\n"
      "nRows=2\n"
      "nColumns=3\n"
      "inDegrees=yes\n"
      "endheader\n"
      "time\tleft_knee_flexion\tright_knee_flexion\n"
      "0.000000\t30.000000\t-5.250000\n"
      "0.033333\t29.500000\tnan\n";
  absl::StatusOr<std::string> text =
      FormatMot("knee", {"left_knee_flexion", "right_knee_flexion"}, {0.0, 0.033333}, degrees);
  ASSERT_THAT(text, IsOk());
  EXPECT_EQ(*text, expected);
  const std::string path = TempPath("knee.mot");
  ASSERT_THAT(WriteMot(path, {"left_knee_flexion", "right_knee_flexion"}, {0.0, 0.033333}, degrees),
              IsOk());
  std::ifstream in(path, std::ios::binary);
  std::stringstream written;
  written << in.rdbuf();
  EXPECT_EQ(written.str(), expected);  // first line: the file's stem
}

TEST(MotWriter, RejectsMismatchedSizesAndBadLabels) {
  const Eigen::MatrixXd degrees = Eigen::MatrixXd::Zero(2, 1);
  EXPECT_THAT(FormatMot("x", {"a", "b"}, {0.0, 1.0}, degrees),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("expected 2 times x 2")));
  EXPECT_THAT(FormatMot("x", {"left knee"}, {0.0, 1.0}, degrees),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("'left knee'")));
  EXPECT_THAT(WriteMot(TempPath("nowhere/x.mot"), {"a"}, {0.0, 1.0}, degrees),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("nowhere/x.mot")));
}

}  // namespace
}  // namespace mocap::io
