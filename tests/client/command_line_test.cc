// The two binaries explain themselves: --help lists the flags and exits 0,
// out-of-range ports are refused, an unreachable server is one clear line
// within --connect_timeout_s, usage errors name the command once and suggest
// the nearest flag; stream --skeleton and the whole-recording methods.
#include "tests/testing/command_line.h"

#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/server/test_server.h"

#ifndef MOCAP_CLI_BINARY
#error "MOCAP_CLI_BINARY must name the mocap-refine executable"
#endif
#ifndef MOCAP_SERVER_BINARY
#error "MOCAP_SERVER_BINARY must name the mocap-refine-server executable"
#endif

namespace mocap::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

int RunServer(const std::string& args, const std::string& out_path) {
  return RunCaptured(std::string(MOCAP_SERVER_BINARY) + " " + args, out_path);
}

// How often `needle` occurs in `text`.
int Count(const std::string& text, const std::string& needle) {
  int count = 0;
  for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) {
    ++count;
  }
  return count;
}

TEST(ServerCommandLine, HelpListsTheServersFlagsAndExitsZero) {
  const std::string out = ::testing::TempDir() + "/server_help.out";
  for (const std::string help : {"--help", "-h"}) {
    ASSERT_EQ(RunServer(help, out), 0) << help << ": " << ReadWholeFile(out + ".err");
    const std::string printed = ReadWholeFile(out);
    EXPECT_THAT(printed, HasSubstr("usage: mocap-refine-server"));
    // A few of the flags server/main.cc defines, with their defaults.
    EXPECT_THAT(printed, HasSubstr("--listen=127.0.0.1:50051"));
    EXPECT_THAT(printed, HasSubstr("--max_sessions=256"));
    EXPECT_THAT(printed, HasSubstr("--drain_timeout_s="));
    EXPECT_THAT(printed, HasSubstr("--metrics_address="));
    EXPECT_THAT(printed, Not(HasSubstr("No flags matched")));
  }
}

TEST(ServerCommandLine, RefusesPortsOutsideTheRangeBeforeServing) {
  const std::string out = ::testing::TempDir() + "/server_port.out";
  EXPECT_EQ(RunServer("--listen 127.0.0.1:99999", out), 2);
  EXPECT_EQ(ReadWholeFile(out + ".err"),
            "mocap-refine-server: --listen 127.0.0.1:99999: port 99999 is outside 0-65535 (0: any "
            "free port)\n");
  EXPECT_EQ(RunServer("--listen=127.0.0.1:0 --metrics_address=127.0.0.1:70000", out), 2);
  EXPECT_THAT(ReadWholeFile(out + ".err"), HasSubstr("--metrics_address 127.0.0.1:70000: port"));
  EXPECT_EQ(RunServer("--listen=127.0.0.1:0 --health_listen=127.0.0.1:http", out), 2);
  EXPECT_THAT(ReadWholeFile(out + ".err"), HasSubstr("the port 'http' is not a number"));
  EXPECT_EQ(RunServer("--listen=50051", out), 2);
  EXPECT_THAT(ReadWholeFile(out + ".err"), HasSubstr("expected HOST:PORT"));
}

TEST(ServerCommandLine, UnknownFlagSuggestsTheNearest) {
  const std::string out = ::testing::TempDir() + "/server_typo.out";
  EXPECT_EQ(RunServer("--lisen=127.0.0.1:0", out), 2);
  EXPECT_EQ(ReadWholeFile(out + ".err"),
            "mocap-refine-server: unknown flag --lisen (did you mean --listen? see --help)\n");
  EXPECT_EQ(RunServer("--listen=127.0.0.1:99999 --max_sesions 3", out), 2);
  EXPECT_THAT(ReadWholeFile(out + ".err"), HasSubstr("did you mean --max_sessions?"));
}

TEST(CliCommandLine, HelpOfEverySubcommandListsItsFlagsAndExitsZero) {
  const std::string out = ::testing::TempDir() + "/cli_help.out";
  ASSERT_EQ(RunCli("--help", out), 0);
  EXPECT_THAT(ReadWholeFile(out), HasSubstr("subcommands:"));
  for (const std::string command : {"convert", "eval", "tune", "stream", "loadtest"}) {
    ASSERT_EQ(RunCli(command + " --help", out), 0) << command << ReadWholeFile(out + ".err");
    const std::string printed = ReadWholeFile(out);
    EXPECT_THAT(printed, HasSubstr("usage: mocap-refine " + command + " [flags]")) << command;
    EXPECT_THAT(printed, HasSubstr("  --")) << command;
  }
  ASSERT_EQ(RunCli("stream --help", out), 0);
  for (const std::string flag : {"--server HOST:PORT", "--connect_timeout_s S", "--skeleton NAME",
                                 "--method NAME", "--input SPEC"}) {
    EXPECT_THAT(ReadWholeFile(out), HasSubstr(flag));
  }
}

TEST(CliCommandLine, UnknownFlagNamesTheCommandOnceAndSuggestsTheNearest) {
  const std::string out = ::testing::TempDir() + "/cli_typo.out";
  EXPECT_EQ(RunCli("convert --inptu x", out), 2);
  const std::string error = ReadWholeFile(out + ".err");
  EXPECT_EQ(error,
            "mocap-refine convert: unknown flag --inptu (did you mean --input? see --help)\n");
  EXPECT_EQ(Count(error, "convert"), 1);
  // One letter short, and a unique prefix.
  EXPECT_EQ(RunCli("stream --metod tkf", out), 2);
  EXPECT_THAT(ReadWholeFile(out + ".err"), HasSubstr("did you mean --method?"));
  EXPECT_EQ(RunCli("stream --checkpoint 5", out), 2);
  EXPECT_THAT(ReadWholeFile(out + ".err"), HasSubstr("did you mean --checkpoint_interval_frames?"));
  // Nothing close: no suggestion.
  EXPECT_EQ(RunCli("eval --zzzzzzzz", out), 2);
  EXPECT_EQ(ReadWholeFile(out + ".err"),
            "mocap-refine eval: unknown flag --zzzzzzzz (see --help)\n");
  EXPECT_EQ(RunCli("strem --input x", out), 2);
  EXPECT_THAT(ReadWholeFile(out + ".err"),
              HasSubstr("mocap-refine: unknown subcommand 'strem' (did you mean stream?)"));
  // Missing values and bad numbers name the command once too.
  EXPECT_EQ(RunCli("stream --rate", out), 2);
  EXPECT_EQ(ReadWholeFile(out + ".err"), "mocap-refine stream: --rate needs a value (HZ)\n");
}

TEST(CliCommandLine, StreamRefusesServerPortsOutsideTheRange) {
  const std::string out = ::testing::TempDir() + "/cli_port.out";
  EXPECT_EQ(RunCli("stream --server 127.0.0.1:99999 --input synthetic:1 --quiet", out), 2);
  EXPECT_EQ(ReadWholeFile(out + ".err"),
            "mocap-refine stream: --server '127.0.0.1:99999': port 99999 is outside 1-65535\n");
  EXPECT_EQ(RunCli("stream --server 127.0.0.1:50051,127.0.0.1:0 --input synthetic:1 --quiet", out),
            2);
  EXPECT_THAT(ReadWholeFile(out + ".err"), HasSubstr("'127.0.0.1:0': port 0 is outside 1-65535"));
  EXPECT_EQ(RunCli("loadtest --server 127.0.0.1:65536 --sessions 1 --duration_s 1", out), 2);
  EXPECT_THAT(ReadWholeFile(out + ".err"), HasSubstr("port 65536 is outside 1-65535"));
}

TEST(CliCommandLine, UnreachableServerIsOneLineNamingWhatWasTriedAndWhatToCheck) {
  const std::string out = ::testing::TempDir() + "/cli_down.out";
  // Nobody listens on port 1. The default --max_reconnects (20) would take
  // 20 attempts of 1 s each; --connect_timeout_s bounds the whole open.
  EXPECT_EQ(
      RunCli("stream --server 127.0.0.1:1 --connect_timeout_s 1 --input synthetic:1 --quiet", out),
      1);
  const std::string error = ReadWholeFile(out + ".err");
  EXPECT_EQ(Count(error, "\n"), 1) << error;
  EXPECT_THAT(error, HasSubstr("mocap-refine stream: cannot connect to mocap-refine-server at "
                               "127.0.0.1:1 within 1 s (plaintext): check that the server is "
                               "running there"));
  EXPECT_THAT(error, Not(HasSubstr("gave up after")));
  // A list names every server tried.
  EXPECT_EQ(RunCli("stream --server 127.0.0.1:1,127.0.0.1:2 --connect_timeout_s 0.5 --input "
                   "synthetic:1 --quiet",
                   out),
            1);
  EXPECT_THAT(ReadWholeFile(out + ".err"), HasSubstr("at 127.0.0.1:1, 127.0.0.1:2 within 0.5 s"));
}

TEST(CliCommandLine, WholeRecordingMethodsPointAtRefine) {
  const std::string out = ::testing::TempDir() + "/cli_offline.out";
  for (const std::string method : {"offline", "rts", "butterworth"}) {
    EXPECT_EQ(RunCli("stream --input synthetic:1 --quiet --method " + method, out), 2) << method;
    EXPECT_EQ(ReadWholeFile(out + ".err"),
              absl::StrCat("mocap-refine stream: --method ", method,
                           " is a whole-recording method, not a streaming one: it is available "
                           "through `mocap-refine refine --method ",
                           method, "`\n"));
  }
}

TEST(CliCommandLine, StreamSkeletonNamesTheInputsSkeleton) {
  absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start({});
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string dir = ::testing::TempDir();
  const std::string base =
      absl::StrCat("stream --server ", (*server)->address(), " --as_fast_as_possible --quiet ");
  // The synthetic walk on the lower-limb skeleton; its refined positions as CSV.
  ASSERT_EQ(RunCli(base + "--input synthetic:1 --rate 30 --skeleton lower6 --output " + dir +
                       "/lower6.csv --json " + dir + "/lower6.json",
                   dir + "/skeleton.out"),
            0)
      << ReadWholeFile(dir + "/skeleton.out.err");
  EXPECT_THAT(ReadWholeFile(dir + "/lower6.json"), HasSubstr("\"skeleton\": \"lower6\""));
  EXPECT_THAT(ReadWholeFile(dir + "/lower6.json"), HasSubstr("\"results\": 30"));  // 1 s, 30 Hz
  // That CSV read as lower6 streams; read as cmu21 its columns are wrong, and
  // the message says which.
  EXPECT_EQ(RunCli(base + "--input " + dir + "/lower6.csv --skeleton lower6", dir + "/csv.out"), 0)
      << ReadWholeFile(dir + "/csv.out.err");
  EXPECT_EQ(RunCli(base + "--input " + dir + "/lower6.csv --skeleton cmu21", dir + "/csv.out"), 2);
  EXPECT_THAT(ReadWholeFile(dir + "/csv.out.err"), HasSubstr("(skeleton cmu21)"));
  EXPECT_EQ(RunCli(base + "--input synthetic:1 --skeleton lower7", dir + "/csv.out"), 2);
  EXPECT_THAT(ReadWholeFile(dir + "/csv.out.err"),
              HasSubstr("--skeleton: unknown skeleton 'lower7'; known: cmu21, lower6"));
}

}  // namespace
}  // namespace mocap::testing
