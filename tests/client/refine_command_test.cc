// mocap-refine refine and skeletons, the binary: a file in, files out. The
// JSON's numbers against an independent computation from the files, the
// TRC round trip, every method, the folder mode, and the exit code and
// message of each kind of bad input (with nothing written under the output
// name).
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <regex>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/io/csv.h"
#include "core/motion/motion.h"
#include "core/pipeline/refiner.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/command_line.h"
#include "tests/testing/shared_data.h"

#ifndef MOCAP_CLI_BINARY
#error "MOCAP_CLI_BINARY must name the mocap-refine executable"
#endif

namespace mocap::cli {
namespace {

using ::mocap::testing::ReadWholeFile;
using ::mocap::testing::RunCli;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

bool Exists(const std::string& path) {
  struct stat info;
  return ::stat(path.c_str(), &info) == 0;
}

// The number after "key": in text (the first one); NaN when absent.
double NumberAt(const std::string& text, const std::string& key) {
  std::smatch match;
  const std::regex pattern(absl::StrCat("\"", key, "\": *(-?[0-9.eE+-]+)"));
  if (!std::regex_search(text, match, pattern)) return std::nan("");
  return std::stod(match[1].str());
}

// The text of the first {...} after "key": (no nested objects inside).
std::string ObjectAt(const std::string& text, const std::string& key) {
  const size_t at = text.find(absl::StrCat("\"", key, "\":"));
  if (at == std::string::npos) return "";
  const size_t begin = text.find('{', at);
  return text.substr(begin, text.find('}', begin) - begin + 1);
}

// A noisy 3 s walk (AWGN, σ = 2 cm) as CSV, written once per test.
std::string NoisyWalk(const std::string& dir) {
  const std::string path = dir + "/noisy_walk.csv";
  EXPECT_EQ(RunCli(absl::StrCat("convert --input synthetic:3 --rate 30 --noise awgn --sigma 0.02 "
                                "--seed 5 --output ",
                                path),
                   dir + "/convert.out"),
            0)
      << ReadWholeFile(dir + "/convert.out.err");
  return path;
}

TEST(RefineCommand, WritesEveryOutputAndQualityNumbersAnIndependentComputationConfirms) {
  const std::string dir = ::testing::TempDir() + "refine_outputs";
  ::mkdir(dir.c_str(), 0777);
  const std::string input = NoisyWalk(dir);
  ASSERT_EQ(RunCli(absl::StrCat("refine --input ", input, " --method default --output ", dir,
                                "/refined.csv --angles_output ", dir, "/angles.mot --report ", dir,
                                "/report.html --json ", dir, "/quality.json"),
                   dir + "/refine.out"),
            0)
      << ReadWholeFile(dir + "/refine.out.err");
  absl::StatusOr<motion::Recording> raw = io::ReadCsv(input);
  absl::StatusOr<motion::Recording> refined = io::ReadCsv(dir + "/refined.csv");
  ASSERT_TRUE(raw.ok()) << raw.status();
  ASSERT_TRUE(refined.ok()) << refined.status();
  ASSERT_EQ(refined->frame_count(), raw->frame_count());  // 3 s at 30 Hz: 90
  EXPECT_EQ(raw->frame_count(), 90);

  // Independent: RMS second difference over joints, axes and frames, and each
  // bone's SD over the frames, from the files (printed to the micrometre).
  const auto jitter = [](const motion::Recording& r) {
    double sum = 0.0;
    int64_t count = 0;
    for (int k = 1; k + 1 < r.frame_count(); ++k) {
      sum +=
          (r.frames[k + 1].positions_m - 2 * r.frames[k].positions_m + r.frames[k - 1].positions_m)
              .squaredNorm();
      count += 3 * r.skeleton.joint_count();
    }
    return std::sqrt(sum / static_cast<double>(count));
  };
  const auto bone_sd = [](const motion::Recording& r, int m) {
    double sum = 0.0, squares = 0.0;
    for (const motion::Frame& f : r.frames) {
      const double length = motion::BoneLengths(r.skeleton, f.positions_m)[m];
      sum += length;
      squares += length * length;
    }
    const double n = r.frame_count();
    return std::sqrt(std::max(0.0, squares / n - (sum / n) * (sum / n)));
  };
  const std::string json = ReadWholeFile(dir + "/quality.json");
  EXPECT_EQ(NumberAt(json, "frames"), 90);
  EXPECT_EQ(NumberAt(json, "joints"), 21);
  EXPECT_EQ(NumberAt(json, "missing_joint_frames"), 0);
  const std::string jitter_json = ObjectAt(json, "jitter_m");
  // The files round to 1 µm; a second difference of three roundings moves by ≤ 2 µm.
  EXPECT_NEAR(NumberAt(jitter_json, "raw"), jitter(*raw), 2e-6);
  EXPECT_NEAR(NumberAt(jitter_json, "refined"), jitter(*refined), 2e-6);
  EXPECT_LT(NumberAt(jitter_json, "refined"), NumberAt(jitter_json, "raw"));
  const std::string thigh = raw->skeleton.bones()[1].name;
  const std::string thigh_json = ObjectAt(json, thigh);
  ASSERT_FALSE(thigh_json.empty()) << thigh << " in " << json;
  EXPECT_NEAR(NumberAt(thigh_json, "raw"), bone_sd(*raw, 1), 2e-6);
  EXPECT_NEAR(NumberAt(thigh_json, "refined"), bone_sd(*refined, 1), 2e-6);
  EXPECT_LT(NumberAt(ObjectAt(json, "bone_length_sd_m"), "refined"),
            NumberAt(ObjectAt(json, "bone_length_sd_m"), "raw"));
  EXPECT_GT(NumberAt(json, "mean_position_sigma_m"), 0.0);
  EXPECT_LT(NumberAt(json, "mean_position_sigma_m"), 0.05);

  // The angles file: OpenSim's header, one row per frame.
  const std::string mot = ReadWholeFile(dir + "/angles.mot");
  EXPECT_THAT(mot, HasSubstr("nRows=90"));
  EXPECT_THAT(mot, HasSubstr("left_knee_flexion"));
  const std::string report = ReadWholeFile(dir + "/report.html");
  EXPECT_THAT(report, HasSubstr("<div id=\"summary\">"));
  EXPECT_THAT(report, Not(HasSubstr("data-label=\"truth\"")));  // a file has no truth
  // Nothing was left beside the outputs (temporary files are renamed).
  EXPECT_FALSE(Exists(dir + "/refined.csv.tmp-"));
}

TEST(RefineCommand, TrcRoundTripGivesTheSamePositionsToTheTrcPrecision) {
  const std::string dir = ::testing::TempDir() + "refine_trc";
  ::mkdir(dir.c_str(), 0777);
  ASSERT_EQ(
      RunCli(absl::StrCat("refine --input synthetic:2 --output ", dir, "/x.trc"), dir + "/a.out"),
      0)
      << ReadWholeFile(dir + "/a.out.err");
  ASSERT_EQ(
      RunCli(absl::StrCat("refine --input synthetic:2 --output ", dir, "/x.csv"), dir + "/b.out"),
      0);
  ASSERT_EQ(
      RunCli(absl::StrCat("refine --input ", dir, "/x.trc --method raw --output ", dir, "/y.csv"),
             dir + "/c.out"),
      0)
      << ReadWholeFile(dir + "/c.out.err");
  absl::StatusOr<motion::Recording> x = io::ReadCsv(dir + "/x.csv");
  absl::StatusOr<motion::Recording> y = io::ReadCsv(dir + "/y.csv");
  ASSERT_TRUE(x.ok()) << x.status();
  ASSERT_TRUE(y.ok()) << y.status();
  ASSERT_EQ(x->frame_count(), 240);  // 2 s at 120 Hz
  ASSERT_EQ(y->frame_count(), x->frame_count());
  EXPECT_EQ(y->skeleton.name(), "cmu21");  // inferred from the TRC's marker names
  double worst = 0.0;
  for (int k = 0; k < x->frame_count(); ++k) {
    EXPECT_EQ(y->frames[k].capture_time_us, x->frames[k].capture_time_us);
    worst = std::max(worst,
                     (y->frames[k].positions_m - x->frames[k].positions_m).cwiseAbs().maxCoeff());
  }
  // Both print "%.6f" metres of the same refined positions: the TRC's precision, 1 µm.
  EXPECT_LE(worst, 1e-6 + 1e-12);
}

TEST(RefineCommand, EveryMethodRunsAndTheTruthOnlyOnesExplainWhyNot) {
  const std::string dir = ::testing::TempDir();
  std::vector<std::string> methods = pipeline::MethodNames();
  for (const char* name : {"offline", "rts", "butterworth"}) methods.push_back(name);
  for (const std::string& method : methods) {
    const bool needs_truth = method.size() > 4 && method.substr(method.size() - 4) == "_ref";
    const int code = RunCli(
        absl::StrCat("refine --input synthetic:1 --method ", method, " --json ", dir, "/m.json"),
        dir + "/m.out");
    if (needs_truth) {
      EXPECT_EQ(code, 2) << method;
      EXPECT_THAT(ReadWholeFile(dir + "/m.out.err"), HasSubstr("needs the true bone lengths"));
    } else {
      EXPECT_EQ(code, 0) << method << ": " << ReadWholeFile(dir + "/m.out.err");
      EXPECT_EQ(NumberAt(ReadWholeFile(dir + "/m.json"), "frames"), 120) << method;
    }
  }
  EXPECT_EQ(RunCli("refine --input synthetic:1 --method default --lag_ms 100", dir + "/l.out"), 0)
      << ReadWholeFile(dir + "/l.out.err");
  EXPECT_EQ(RunCli("refine --input synthetic:1 --method offline --lag_ms 100", dir + "/l.out"), 2);
  EXPECT_THAT(ReadWholeFile(dir + "/l.out.err"), HasSubstr("--lag_ms does not apply"));
}

TEST(RefineCommand, AFolderWithOutputDirWritesOneSetPerInput) {
  const std::string dir = ::testing::TempDir() + "refine_folder";
  const std::string in = dir + "/in", out = dir + "/out";
  ::mkdir(dir.c_str(), 0777);
  ::mkdir(in.c_str(), 0777);
  for (const char* name : {"a", "b"}) {
    ASSERT_EQ(RunCli(absl::StrCat("convert --input synthetic:1 --output ", in, "/", name, ".csv"),
                     dir + "/c.out"),
              0);
  }
  std::ofstream(in + "/notes.txt") << "not a recording\n";
  ASSERT_EQ(RunCli(absl::StrCat("refine --input ", in, " --output_dir ", out,
                                " --output .trc --angles_output .mot --json ", dir, "/all.json"),
                   dir + "/r.out"),
            0)
      << ReadWholeFile(dir + "/r.out.err");
  for (const char* name : {"a", "b"}) {
    for (const char* suffix : {".refined.trc", ".angles.mot", ".report.html"}) {
      EXPECT_TRUE(Exists(absl::StrCat(out, "/", name, suffix))) << name << suffix;
    }
  }
  const std::string json = ReadWholeFile(dir + "/all.json");
  EXPECT_THAT(json, HasSubstr(absl::StrCat("\"input\": \"", in, "/a.csv\"")));
  EXPECT_THAT(json, HasSubstr(absl::StrCat("\"input\": \"", in, "/b.csv\"")));
  // Several inputs and one output name: a usage error.
  EXPECT_EQ(
      RunCli(absl::StrCat("refine --input ", in, " --output ", dir, "/one.csv"), dir + "/r.out"),
      2);
  EXPECT_THAT(ReadWholeFile(dir + "/r.out.err"), HasSubstr("use --output_dir"));
}

TEST(RefineCommand, BadInputExitsTwoNamingFileAndLineAndWritesNothing) {
  const std::string dir = ::testing::TempDir() + "refine_bad";
  ::mkdir(dir.c_str(), 0777);
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir + "/" + name) << text;
    return dir + "/" + name;
  };
  const std::string lower6_header =
      "time_s,LeftHip_x,LeftHip_y,LeftHip_z,LeftKnee_x,LeftKnee_y,LeftKnee_z\n";
  const std::string femur = write("femur.csv", lower6_header +
                                                   "0,0,900,0,0,500,0\n"
                                                   "0.1,0,900,0,0,500,0\n");
  const std::string map = write("map.csv", "column_name,joint\nLeftHip,LeftHip\nLeftKnee,Knee\n");
  const std::string small = write("small.csv", lower6_header +
                                                   "0,0,0.9,0,0,0.5,0\n"
                                                   "0.1,0,0.9,0,0,0.5,0\n");
  struct Case {
    std::string args, message;
  };
  const std::string out = dir + "/out.csv";
  for (const Case& c : {
           Case{"--input " + dir + "/absent.csv", "absent.csv"},
           Case{"--input " + dir + "/absent_folder/", "absent_folder"},
           Case{"--input " + small + " --skeleton octopus", "unknown skeleton 'octopus'"},
           Case{"--input " + small + " --joint_map " + map,
                "map.csv:3: joint 'Knee' is not a joint of any built-in skeleton"},
           Case{"--input " + write("headless.trc", "Frame#\tTime\n1\t0\n"),
                "headless.trc:1: not a TRC file"},
           Case{"--input " + write("empty_frames.json", "{\"k4abt_sdk_version\": \"1.1\"}"),
                "empty_frames.json: no \"frames\" array"},
           Case{"--input " + femur, "femur.csv: bone 'LeftHip-LeftKnee' is 400 m long"},
           Case{"--input " + small + " --units inches", "--units: unknown units 'inches'"},
           Case{"--input " + small + " --method kalman", "unknown method 'kalman'"},
           Case{"--input " + small + " --output " + dir + "/out.xlsx", "expected a .csv or .trc"},
           Case{"--input " + small + " --frobnicate", "unknown flag --frobnicate"},
           Case{"", "--input is required"},
       }) {
    std::remove(out.c_str());
    const std::string args =
        c.args.find("--output") == std::string::npos ? c.args + " --output " + out : c.args;
    EXPECT_EQ(RunCli("refine " + args, dir + "/bad.out"), 2) << args;
    EXPECT_THAT(ReadWholeFile(dir + "/bad.out.err"), HasSubstr(c.message)) << args;
    EXPECT_FALSE(Exists(out)) << args;
  }
  // Millimetres said so are fine (and the femur is 0.4 m).
  EXPECT_EQ(RunCli("refine --input " + femur + " --units mm --output " + out, dir + "/mm.out"), 0)
      << ReadWholeFile(dir + "/mm.out.err");
  // An output folder that does not exist: an I/O failure, 1.
  EXPECT_EQ(
      RunCli("refine --input " + small + " --output " + dir + "/no_dir/x.csv", dir + "/io.out"), 1);
  EXPECT_THAT(ReadWholeFile(dir + "/io.out.err"), HasSubstr("no_dir/x.csv"));
}

TEST(RefineCommand, ACutOffLastFrameIsDroppedWithAWarningNamingFileAndLine) {
  const std::string dir = ::testing::TempDir() + "refine_cut";
  ::mkdir(dir.c_str(), 0777);
  ASSERT_EQ(RunCli(absl::StrCat("convert --input synthetic:1 --rate 30 --output ", dir, "/w.csv"),
                   dir + "/c.out"),
            0);
  std::string text = ReadWholeFile(dir + "/w.csv");
  text.resize(text.size() - 40);  // into the last row
  std::ofstream(dir + "/cut.csv") << text;
  ASSERT_EQ(RunCli(absl::StrCat("refine --input ", dir, "/cut.csv --json ", dir, "/cut.json"),
                   dir + "/r.out"),
            0)
      << ReadWholeFile(dir + "/r.out.err");
  // 30 rows after the header (lines 2-31): the last, line 31, is cut off.
  EXPECT_THAT(ReadWholeFile(dir + "/r.out.err"),
              HasSubstr(absl::StrCat("warning: ", dir, "/cut.csv:31: the last frame is cut off")));
  EXPECT_EQ(NumberAt(ReadWholeFile(dir + "/cut.json"), "frames"), 29);
}

TEST(RefineCommand, RefinesTheKrajjatKinectRecording) {
  MOCAP_REQUIRE_SHARED_DATA(path, "kinect/kinect_v2_krajjat_sequence.tsv");
  const std::string dir = ::testing::TempDir();
  ASSERT_EQ(RunCli(absl::StrCat("refine --input ", path, " --json ", dir, "/krajjat.json"),
                   dir + "/k.out"),
            0)
      << ReadWholeFile(dir + "/k.out.err");
  const std::string json = ReadWholeFile(dir + "/krajjat.json");
  EXPECT_EQ(NumberAt(json, "frames"), 1100);
  EXPECT_EQ(NumberAt(json, "joints"), 25);
  // The file lacks 4 of the 25 Kinect v2 joints (HandTip and Thumb, both sides) in every frame.
  EXPECT_EQ(NumberAt(json, "missing_joint_frames"), 4 * 1100);
  // A Kinect v2 file gets its sensor's profile, as a server session would.
  EXPECT_THAT(json, HasSubstr("\"sensor\": \"kinect_v2\""));
}

// The rows of a CSV table as numbers (header dropped).
std::vector<std::vector<double>> CsvRows(const std::string& text) {
  std::vector<std::vector<double>> rows;
  for (absl::string_view line : absl::StrSplit(text, '\n', absl::SkipEmpty())) {
    if (absl::StartsWith(line, "time_s")) continue;
    std::vector<double> row;
    for (absl::string_view field : absl::StrSplit(line, ',')) {
      double value = std::nan("");
      if (!absl::SimpleAtod(field, &value)) value = std::nan("");
      row.push_back(value);
    }
    rows.push_back(row);
  }
  return rows;
}

// The mean of column a over the rows with time (column 0) ≤ until_s, NaN
// values left out; NaN when no row counts.
double ColumnMean(const std::vector<std::vector<double>>& rows, size_t a, double until_s) {
  double sum = 0.0;
  int count = 0;
  for (const std::vector<double>& row : rows) {
    if (row[0] <= until_s + 1e-9 && std::isfinite(row[a])) {
      sum += row[a];
      ++count;
    }
  }
  return count > 0 ? sum / count : std::nan("");
}

TEST(RefineCommand, NeutralSubtractsEachAnglesMeanOverTheFirstSeconds) {
  const std::string dir = ::testing::TempDir() + "refine_neutral";
  ::mkdir(dir.c_str(), 0777);
  const std::string input = NoisyWalk(dir);
  ASSERT_EQ(RunCli(absl::StrCat("refine --input ", input, " --angles_output ", dir, "/plain.csv"),
                   dir + "/plain.out"),
            0);
  ASSERT_EQ(RunCli(absl::StrCat("refine --input ", input, " --neutral_s 1 --angles_output ", dir,
                                "/neutral.csv --json ", dir, "/neutral.json"),
                   dir + "/neutral.out"),
            0)
      << ReadWholeFile(dir + "/neutral.out.err");
  const std::vector<std::vector<double>> plain = CsvRows(ReadWholeFile(dir + "/plain.csv"));
  const std::vector<std::vector<double>> neutral = CsvRows(ReadWholeFile(dir + "/neutral.csv"));
  ASSERT_EQ(plain.size(), neutral.size());
  ASSERT_GT(plain.size(), 31u);
  // Independently: the mean of each column of the plain angles over t ≤ 1 s.
  for (size_t a = 1; a < plain.front().size(); ++a) {
    const double mean = ColumnMean(plain, a, 1.0);
    ASSERT_TRUE(std::isfinite(mean)) << "column " << a;
    for (size_t k = 0; k < plain.size(); ++k) {
      // The CSV's printed precision (6 decimals) on both sides.
      ASSERT_NEAR(neutral[k][a], plain[k][a] - mean, 2e-6) << "column " << a << " row " << k;
    }
  }
  EXPECT_THAT(ReadWholeFile(dir + "/neutral.json"), HasSubstr("\"neutral_deg\""));
  EXPECT_EQ(RunCli(absl::StrCat("refine --input ", input, " --neutral_s -1"), dir + "/bad.out"), 2);
  EXPECT_THAT(ReadWholeFile(dir + "/bad.out.err"), HasSubstr("--neutral_s"));
}

TEST(RefineCommand, NeutralInputSubtractsTheStaticTrialsMeanAngles) {
  const std::string dir = ::testing::TempDir() + "refine_static";
  ::mkdir(dir.c_str(), 0777);
  const std::string input = NoisyWalk(dir);
  const std::string trial = dir + "/static.csv";  // another recording of the same skeleton
  ASSERT_EQ(RunCli(absl::StrCat("convert --input synthetic:1 --rate 30 --noise awgn --sigma 0.02 "
                                "--seed 9 --output ",
                                trial),
                   dir + "/static.out"),
            0);
  ASSERT_EQ(RunCli(absl::StrCat("refine --input ", input, " --angles_output ", dir, "/plain.csv"),
                   dir + "/plain.out"),
            0);
  ASSERT_EQ(
      RunCli(absl::StrCat("refine --input ", trial, " --angles_output ", dir, "/trial_angles.csv"),
             dir + "/trial.out"),
      0);
  ASSERT_EQ(
      RunCli(absl::StrCat("refine --input ", input, " --neutral_input ", trial, " --angles_output ",
                          dir, "/neutral.csv --json ", dir, "/neutral.json"),
             dir + "/neutral.out"),
      0)
      << ReadWholeFile(dir + "/neutral.out.err");
  const std::vector<std::vector<double>> plain = CsvRows(ReadWholeFile(dir + "/plain.csv"));
  const std::vector<std::vector<double>> trial_angles =
      CsvRows(ReadWholeFile(dir + "/trial_angles.csv"));
  const std::vector<std::vector<double>> neutral = CsvRows(ReadWholeFile(dir + "/neutral.csv"));
  ASSERT_EQ(plain.size(), neutral.size());
  ASSERT_FALSE(trial_angles.empty());
  // Independently: each column's mean over the whole static trial, refined alone.
  for (size_t a = 1; a < plain.front().size(); ++a) {
    const double mean = ColumnMean(trial_angles, a, std::numeric_limits<double>::infinity());
    ASSERT_TRUE(std::isfinite(mean)) << "column " << a;
    for (size_t k = 0; k < plain.size(); ++k) {
      ASSERT_NEAR(neutral[k][a], plain[k][a] - mean, 2e-6) << "column " << a << " row " << k;
    }
  }
  const std::string json = ReadWholeFile(dir + "/neutral.json");
  EXPECT_THAT(json, HasSubstr("\"neutral_deg\""));
  EXPECT_THAT(json, HasSubstr(absl::StrCat("\"neutral_input\": \"", trial, "\"")));

  // A static trial of another skeleton is refused, naming both files.
  const std::string lower6 = dir + "/static_lower6.csv";
  ASSERT_EQ(RunCli(absl::StrCat("convert --input synthetic:1 --skeleton lower6 --output ", lower6),
                   dir + "/lower6.out"),
            0)
      << ReadWholeFile(dir + "/lower6.out.err");
  EXPECT_EQ(RunCli(absl::StrCat("refine --input ", input, " --neutral_input ", lower6,
                                " --angles_output ", dir, "/never.csv"),
                   dir + "/mismatch.out"),
            2);
  EXPECT_THAT(ReadWholeFile(dir + "/mismatch.out.err"),
              AllOf(HasSubstr(lower6), HasSubstr(input), HasSubstr("skeleton")));
  EXPECT_FALSE(Exists(dir + "/never.csv"));
  EXPECT_EQ(RunCli(absl::StrCat("refine --input ", input, " --neutral_input ", dir, "/absent.csv"),
                   dir + "/absent.out"),
            2);
  EXPECT_THAT(ReadWholeFile(dir + "/absent.out.err"), HasSubstr("--neutral_input"));
}

TEST(RefineCommand, TheSensorProfileIsTheSkeletonsOwnUnlessNamed) {
  const std::string dir = ::testing::TempDir() + "refine_sensor";
  ::mkdir(dir.c_str(), 0777);
  const std::string input = NoisyWalk(dir);
  ASSERT_EQ(RunCli(absl::StrCat("refine --input ", input, " --output ", dir, "/own.csv --json ",
                                dir, "/own.json"),
                   dir + "/own.out"),
            0)
      << ReadWholeFile(dir + "/own.out.err");
  EXPECT_THAT(ReadWholeFile(dir + "/own.json"), HasSubstr("\"sensor\": \"awgn\""));  // cmu21
  ASSERT_EQ(RunCli(absl::StrCat("refine --input ", input, " --sensor kinect_v2 --output ", dir,
                                "/kinect.csv --json ", dir, "/kinect.json"),
                   dir + "/kinect.out"),
            0)
      << ReadWholeFile(dir + "/kinect.out.err");
  EXPECT_THAT(ReadWholeFile(dir + "/kinect.json"), HasSubstr("\"sensor\": \"kinect_v2\""));
  // The profile's σ = 2 cm instead of 7 cm: a different refinement.
  EXPECT_NE(ReadWholeFile(dir + "/kinect.csv"), ReadWholeFile(dir + "/own.csv"));
  EXPECT_EQ(RunCli(absl::StrCat("refine --input ", input, " --sensor kinect_v9"), dir + "/bad.out"),
            2);
  EXPECT_THAT(ReadWholeFile(dir + "/bad.out.err"), HasSubstr("unknown sensor profile 'kinect_v9'"));
}

TEST(RefineCommand, DrawsAProgressBarOnlyOnATerminal) {
  const std::string dir = ::testing::TempDir();
  const std::string command = absl::StrCat(MOCAP_CLI_BINARY, " refine --input synthetic:2");
  ASSERT_EQ(::mocap::testing::RunCaptured(command, dir + "/plain.out"), 0);
  const std::string plain = ReadWholeFile(dir + "/plain.out.err");
  EXPECT_THAT(plain, HasSubstr("refine: synthetic:2: 240 frames of cmu21"));
  EXPECT_THAT(plain, Not(HasSubstr("%")));
  EXPECT_THAT(plain, Not(HasSubstr("\r")));
  // util-linux `script` runs the command on a pseudo-terminal.
  if (::mocap::testing::RunCaptured("command -v script", dir + "/which.out") != 0) {
    GTEST_SKIP() << "`script` (util-linux) is absent: cannot run refine on a terminal";
  }
  ASSERT_EQ(::mocap::testing::RunCaptured(absl::StrCat("script -qec '", command, "' /dev/null"),
                                          dir + "/tty.out"),
            0);
  const std::string tty = ReadWholeFile(dir + "/tty.out");
  EXPECT_THAT(tty, HasSubstr("] 100% 1/1 synthetic:2"));
  EXPECT_THAT(tty, HasSubstr("refine: synthetic:2: 240 frames of cmu21"));
}

TEST(SkeletonsCommand, ListsEveryBuiltInWithJointsBonesAndAngles) {
  const std::string dir = ::testing::TempDir();
  ASSERT_EQ(RunCli("skeletons", dir + "/s.out"), 0);
  const std::string text = ReadWholeFile(dir + "/s.out");
  EXPECT_THAT(text, HasSubstr("kinect_v2: 25 joints, 24 bones"));
  EXPECT_THAT(text, HasSubstr("azure_kinect: 32 joints, 31 bones"));
  EXPECT_THAT(text, HasSubstr("lower6: 6 joints, 5 bones"));
  EXPECT_THAT(text, HasSubstr("LeftKnee (LeftHip)"));
  ASSERT_EQ(RunCli("skeletons --name azure_kinect --json", dir + "/s.json"), 0);
  const std::string json = ReadWholeFile(dir + "/s.json");
  EXPECT_THAT(json, HasSubstr("\"name\": \"SPINE_NAVEL\", \"parent\": \"PELVIS\""));
  EXPECT_THAT(json, HasSubstr("\"left_knee_flexion\""));
  EXPECT_THAT(json, Not(HasSubstr("kinect_v2")));
  EXPECT_EQ(RunCli("skeletons --name octopus", dir + "/s.out"), 2);
  EXPECT_THAT(ReadWholeFile(dir + "/s.out.err"), HasSubstr("octopus"));
}

TEST(Subcommands, EveryHelpNamesTheExitCodes) {
  const std::string dir = ::testing::TempDir();
  for (const char* command :
       {"refine", "skeletons", "convert", "eval", "tune", "stream", "loadtest"}) {
    ASSERT_EQ(RunCli(absl::StrCat(command, " --help"), dir + "/h.out"), 0) << command;
    EXPECT_THAT(ReadWholeFile(dir + "/h.out"), HasSubstr("exit codes: 0 success, 1 I/O failure"))
        << command;
  }
  // Every command that reads recordings takes the reading flags.
  for (const char* command : {"refine", "convert", "eval", "tune", "stream", "loadtest"}) {
    ASSERT_EQ(RunCli(absl::StrCat(command, " --help"), dir + "/h.out"), 0) << command;
    EXPECT_THAT(ReadWholeFile(dir + "/h.out"), HasSubstr("--skip_frames")) << command;
  }
}

TEST(StreamCommand, AWholeRecordingMethodPointsToRefine) {
  const std::string dir = ::testing::TempDir();
  EXPECT_EQ(RunCli("stream --input synthetic:1 --method offline", dir + "/s.out"), 2);
  EXPECT_THAT(ReadWholeFile(dir + "/s.out.err"), HasSubstr("mocap-refine refine --method offline"));
}

}  // namespace
}  // namespace mocap::cli
