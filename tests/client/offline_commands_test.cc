// mocap-refine convert, eval and tune, the binary: eval's tables against an
// independent computation from the files convert writes, the JSON keys the
// issue names, and the errors bad flags get.
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/io/csv.h"
#include "core/motion/motion.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/command_line.h"

#ifndef MOCAP_CLI_BINARY
#error "MOCAP_CLI_BINARY must name the mocap-refine executable"
#endif

namespace mocap::cli {
namespace {

using ::mocap::testing::ReadWholeFile;
using ::mocap::testing::RunCli;

using ::testing::HasSubstr;

// The object of `method` in the JSON's "results" array, as text.
std::string ResultObject(const std::string& json, const std::string& method) {
  const size_t at = json.find(absl::StrCat("\"method\": \"", method, "\""));
  if (at == std::string::npos) return "";
  // The result's whole object: from its brace to the one that balances it.
  const size_t begin = json.rfind('{', at);
  int depth = 0;
  for (size_t i = begin; i < json.size(); ++i) {
    if (json[i] == '{') ++depth;
    if (json[i] == '}' && --depth == 0) return json.substr(begin, i - begin + 1);
  }
  return "";
}

// The number after "key": in text; NaN when absent.
double NumberAt(const std::string& text, const std::string& key) {
  std::smatch match;
  const std::regex pattern(absl::StrCat("\"", key, "\": *(-?[0-9.eE+-]+)"));
  if (!std::regex_search(text, match, pattern)) return std::nan("");
  return std::stod(match[1].str());
}

TEST(EvalCommand, RawRowEqualsAnIndependentComputationFromConvertsFiles) {
  const std::string dir = ::testing::TempDir();
  const std::string noise = "--input synthetic:2 --rate 30 --noise awgn --sigma 0.05 --seed 11";
  ASSERT_EQ(RunCli(absl::StrCat("convert ", noise, " --output ", dir, "/noisy.csv --truth_output ",
                                dir, "/truth.csv"),
                   dir + "/convert.out"),
            0)
      << ReadWholeFile(dir + "/convert.out.err");
  ASSERT_EQ(
      RunCli(absl::StrCat("eval ", noise, " --methods raw,kf,default --json ", dir, "/eval.json"),
             dir + "/eval.out"),
      0)
      << ReadWholeFile(dir + "/eval.out.err");

  // Independent: eq. 29 over every frame, joint and axis of the two files,
  // and the bone-length RMSE against the truth's frame-0 lengths.
  absl::StatusOr<motion::Recording> noisy = io::ReadCsv(dir + "/noisy.csv");
  absl::StatusOr<motion::Recording> truth = io::ReadCsv(dir + "/truth.csv");
  ASSERT_TRUE(noisy.ok()) << noisy.status();
  ASSERT_TRUE(truth.ok()) << truth.status();
  ASSERT_EQ(noisy->frame_count(), truth->frame_count());
  const Eigen::VectorXd true_lengths =
      motion::BoneLengths(truth->skeleton, truth->frames[0].positions_m);
  double squared = 0.0, bone_squared = 0.0;
  int64_t count = 0, bone_count = 0;
  for (int k = 0; k < noisy->frame_count(); ++k) {
    squared += (noisy->frames[k].positions_m - truth->frames[k].positions_m).squaredNorm();
    count += 3 * truth->skeleton.joint_count();
    bone_squared +=
        (motion::BoneLengths(noisy->skeleton, noisy->frames[k].positions_m) - true_lengths)
            .squaredNorm();
    bone_count += truth->skeleton.bone_count();
  }
  const double rmse_cm = 100.0 * std::sqrt(squared / static_cast<double>(count));
  const double bone_rmse_cm = 100.0 * std::sqrt(bone_squared / static_cast<double>(bone_count));

  const std::string json = ReadWholeFile(dir + "/eval.json");
  const std::string raw = ResultObject(json, "raw");
  ASSERT_FALSE(raw.empty()) << json;
  // The CSVs print micrometres: 1e-4 cm covers the rounding.
  EXPECT_NEAR(NumberAt(raw, "joint_rmse_cm"), rmse_cm, 1e-4);
  EXPECT_NEAR(NumberAt(raw, "bone_rmse_cm"), bone_rmse_cm, 1e-4);
  // AWGN with σ = 5 cm per axis: the per-coordinate RMSE is σ within sampling error
  // (2 s at 30 Hz × 63 coordinates ≈ 3800 draws: relative SD ≈ 1/sqrt(2·3800) ≈ 1.2 %).
  EXPECT_NEAR(rmse_cm, 5.0, 0.25);

  for (const std::string method : {"raw", "kf", "default"}) {
    const std::string row = ResultObject(json, method);
    ASSERT_FALSE(row.empty()) << method;
    for (const std::string key :
         {"lag_ms", "joint_rmse_cm", "mpjpe_cm", "bone_rmse_cm", "angle_rmse_deg", "us_per_frame"})
      EXPECT_TRUE(std::isfinite(NumberAt(row, key))) << method << " " << key;
  }
  // Filtering helps on a smooth walk.
  EXPECT_LT(NumberAt(ResultObject(json, "kf"), "joint_rmse_cm"), rmse_cm);
  EXPECT_LT(NumberAt(ResultObject(json, "default"), "joint_rmse_cm"), rmse_cm);
  // The table on stdout names every method.
  const std::string table = ReadWholeFile(dir + "/eval.out");
  EXPECT_THAT(table, HasSubstr("default"));
  EXPECT_THAT(table, HasSubstr("raw"));
}

TEST(OfflineCommands, BadFlagsExitTwoNamingTheFlag) {
  const std::string dir = ::testing::TempDir();
  struct Case {
    std::string args, message;
  };
  for (const Case& c :
       {Case{"eval --input synthetic:1 --sigma -1", "sigma_m"},
        Case{"eval --input synthetic:1 --seed x", "--seed"},
        Case{"eval --input synthetic:1 --noise pink", "pink"},
        Case{"eval --input synthetic:1 --methods kf,nonsense", "nonsense"}, Case{"eval", "--input"},
        Case{"convert --input synthetic:1 --rate abc --output x.csv", "--rate"},
        Case{"tune --input synthetic:1 --rounds 2.5 --output t.txt", "--rounds"},
        Case{"tune --input synthetic:1", "--output"}}) {
    EXPECT_EQ(RunCli(c.args, dir + "/bad.out"), 2) << c.args;
    EXPECT_THAT(ReadWholeFile(dir + "/bad.out.err"), HasSubstr(c.message)) << c.args;
  }
}

}  // namespace
}  // namespace mocap::cli
