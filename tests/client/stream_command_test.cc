// mocap-refine stream, the binary, against the real server on 127.0.0.1:0.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/server/test_server.h"
#include "tests/testing/command_line.h"

#ifndef MOCAP_CLI_BINARY
#error "MOCAP_CLI_BINARY must name the mocap-refine executable"
#endif

namespace mocap::testing {
namespace {

using ::testing::HasSubstr;

TEST(StreamCommand, EqualRunsWriteByteIdenticalFilesAndReportTheErrors) {
  absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start({});
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string dir = ::testing::TempDir();
  for (const std::string run : {"a", "b"}) {
    const std::string args =
        absl::StrCat("stream --server ", (*server)->address(),
                     " --input synthetic:2 --rate 30 --noise dmocap --seed 7 --method tkf"
                     " --as_fast_as_possible --quiet --output ",
                     dir, "/stream_", run, ".csv", " --angles_output ", dir, "/stream_angles_", run,
                     ".csv --json ", dir, "/stream_", run, ".json");
    ASSERT_EQ(RunCli(args, dir + "/stream_" + run + ".out"), 0)
        << ReadWholeFile(dir + "/stream_" + run + ".out.err");
  }
  for (const std::string file : {"stream_%s.csv", "stream_angles_%s.csv", "stream_%s.json"}) {
    const std::string a = ReadWholeFile(dir + "/" + absl::StrReplaceAll(file, {{"%s", "a"}}));
    const std::string b = ReadWholeFile(dir + "/" + absl::StrReplaceAll(file, {{"%s", "b"}}));
    EXPECT_FALSE(a.empty()) << file;
    EXPECT_EQ(a, b) << file;
  }
  const std::string printed = ReadWholeFile(dir + "/stream_a.out");
  EXPECT_THAT(printed, HasSubstr("streamed 60 frames"));  // 2 s at 30 Hz
  EXPECT_THAT(printed, HasSubstr("latency"));
  EXPECT_THAT(printed, HasSubstr("against the truth"));
  const std::string json = ReadWholeFile(dir + "/stream_a.json");
  EXPECT_THAT(json, HasSubstr("\"results\": 60"));
  EXPECT_THAT(json, HasSubstr("\"refined\""));
  EXPECT_THAT(json, HasSubstr("\"sensor\": \"awgn\""));  // a cmu21 session's own profile
}

TEST(StreamCommand, ServerErrorsGetClearMessages) {
  const std::string dir = ::testing::TempDir();
  // Nobody listens on port 1.
  EXPECT_EQ(RunCli("stream --server 127.0.0.1:1 --connect_timeout_s 0.3 --max_reconnects 1 --input "
                   "synthetic:1 --quiet",
                   dir + "/stream_down.out"),
            1);
  EXPECT_THAT(ReadWholeFile(dir + "/stream_down.out.err"), HasSubstr("cannot connect"));
  absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start({});
  ASSERT_TRUE(server.ok());
  // A method that cannot smooth, asked to: the server refuses the session.
  EXPECT_EQ(RunCli(absl::StrCat("stream --server ", (*server)->address(),
                                " --input synthetic:1 --method raw --lag_ms 100 --quiet"),
                   dir + "/stream_refused.out"),
            2);
  EXPECT_THAT(ReadWholeFile(dir + "/stream_refused.out.err"), HasSubstr("INVALID_ARGUMENT"));
  // --sensor goes into SessionOpen.sensor: an unknown one is the server's INVALID_ARGUMENT,
  // a known one comes back in SessionOpened.sensor.
  EXPECT_EQ(RunCli(absl::StrCat("stream --server ", (*server)->address(),
                                " --input synthetic:1 --sensor kinect_v9 --quiet"),
                   dir + "/stream_sensor.out"),
            2);
  EXPECT_THAT(ReadWholeFile(dir + "/stream_sensor.out.err"), HasSubstr("kinect_v9"));
  ASSERT_EQ(RunCli(absl::StrCat("stream --server ", (*server)->address(),
                                " --input synthetic:1 --sensor kinect_v2 --as_fast_as_possible "
                                "--quiet --json ",
                                dir, "/stream_sensor.json"),
                   dir + "/stream_sensor.out"),
            0)
      << ReadWholeFile(dir + "/stream_sensor.out.err");
  EXPECT_THAT(ReadWholeFile(dir + "/stream_sensor.json"), HasSubstr("\"sensor\": \"kinect_v2\""));
}

}  // namespace
}  // namespace mocap::testing
