// mocap-refine loadtest, the binary, against the real server on 127.0.0.1:0:
// a few sessions for about two seconds, checking the report's JSON keys and
// that nothing is lost, admission refusals, and the loopback-only rule.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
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

// The number after "key": (the first occurrence), if any.
std::optional<double> NumberAt(const std::string& json, const std::string& key) {
  const std::regex pattern("\"" + key + "\": (-?[0-9.eE+-]+)");
  std::smatch match;
  if (!std::regex_search(json, match, pattern)) return std::nullopt;
  return std::stod(match[1]);
}

TEST(LoadtestCommand, FewSessionsReportEveryKeyAndLoseNothing) {
  absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start({});
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string dir = ::testing::TempDir();
  const std::string json_path = dir + "/loadtest.json";
  ASSERT_EQ(RunCli(absl::StrCat("loadtest --server ", (*server)->address(),
                                " --input synthetic:4 --rate 30 --sessions 3 --ramp_s 0.3"
                                " --duration_s 1.5 --method default --quiet --server_pid ",
                                getpid(), " --json ", json_path),
                   dir + "/loadtest.out"),
            0)
      << ReadWholeFile(dir + "/loadtest.out.err");
  const std::string json = ReadWholeFile(json_path);
  for (const char* key :
       {"sessions_admitted", "sessions_rejected", "frames_sent", "frames_received", "frames_lost",
        "latency_ms", "p50", "p90", "p99", "p999", "max", "throughput_fps", "server_processing_us",
        "status_codes", "server_cpu_percent", "server_rss_mb", "server_cpu_us_per_frame"}) {
    EXPECT_THAT(json, HasSubstr(absl::StrCat("\"", key, "\": "))) << key;
  }
  EXPECT_EQ(NumberAt(json, "sessions_admitted"), 3.0);
  EXPECT_EQ(NumberAt(json, "sessions_rejected"), 0.0);
  EXPECT_EQ(NumberAt(json, "frames_lost"), 0.0);
  EXPECT_EQ(NumberAt(json, "frames_unexpected"), 0.0);
  // 3 sessions at 30 Hz for at least the 1.5 s after the ramp: ≥ 3·45 frames
  // sent, every one answered.
  const std::optional<double> sent = NumberAt(json, "frames_sent");
  ASSERT_TRUE(sent.has_value());
  EXPECT_GE(*sent, 135.0);
  EXPECT_EQ(NumberAt(json, "frames_received"), sent);
  EXPECT_EQ(NumberAt(json, "OK"), 3.0);  // status_codes: all three closed OK
  // The server runs in this process: /proc gives a resident size.
  const std::optional<double> rss = NumberAt(json, "server_rss_mb");
  ASSERT_TRUE(rss.has_value());
  EXPECT_GT(*rss, 0.0);
  EXPECT_THAT(ReadWholeFile(dir + "/loadtest.out"), HasSubstr("latency (ms)"));
  EXPECT_THAT(ReadWholeFile(dir + "/loadtest.out"), HasSubstr("us per frame answered"));
}

TEST(LoadtestCommand, CountsSessionsTheServerRefuses) {
  server::ServerOptions options;
  options.max_sessions = 2;
  absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start(options);
  ASSERT_TRUE(server.ok()) << server.status();
  const std::string dir = ::testing::TempDir();
  const std::string json_path = dir + "/loadtest_refused.json";
  ASSERT_EQ(RunCli(absl::StrCat("loadtest --server ", (*server)->address(),
                                " --input synthetic:2 --rate 30 --sessions 4 --ramp_s 0.2"
                                " --duration_s 0.5 --quiet --json ",
                                json_path),
                   dir + "/loadtest_refused.out"),
            0)
      << ReadWholeFile(dir + "/loadtest_refused.out.err");
  const std::string json = ReadWholeFile(json_path);
  EXPECT_EQ(NumberAt(json, "sessions_admitted"), 2.0);
  EXPECT_EQ(NumberAt(json, "sessions_rejected"), 2.0);
  EXPECT_EQ(NumberAt(json, "RESOURCE_EXHAUSTED"), 2.0);
  EXPECT_EQ(NumberAt(json, "frames_lost"), 0.0);
  // No --server_pid: no CPU per frame, and no key standing in for it.
  EXPECT_THAT(json, ::testing::Not(HasSubstr("server_cpu_us_per_frame")));
}

TEST(LoadtestCommand, SessionsResumeOnTheNextServerWhenTheFirstDrainsAndLoseNothing) {
  absl::StatusOr<std::unique_ptr<TestServer>> first = TestServer::Start({});
  ASSERT_TRUE(first.ok()) << first.status();
  absl::StatusOr<std::unique_ptr<TestServer>> second = TestServer::Start({});
  ASSERT_TRUE(second.ok()) << second.status();
  const std::string dir = ::testing::TempDir();
  const std::string json_path = dir + "/loadtest_failover.json";
  int exit_code = -1;
  std::thread run([&] {
    exit_code =
        RunCli(absl::StrCat("loadtest --server ", (*first)->address(), ",", (*second)->address(),
                            " --input synthetic:4 --rate 30 --sessions 3 --ramp_s 0.2"
                            " --duration_s 3 --method default --quiet --json ",
                            json_path),
               dir + "/loadtest_failover.out");
  });
  DrainOnceOpen(**first, 3);  // once the three sessions are open there
  run.join();
  ASSERT_EQ(exit_code, 0) << ReadWholeFile(dir + "/loadtest_failover.out.err");
  const std::string json = ReadWholeFile(json_path);
  EXPECT_EQ(NumberAt(json, "sessions_admitted"), 3.0);
  EXPECT_EQ(NumberAt(json, "frames_lost"), 0.0);
  EXPECT_EQ(NumberAt(json, "frames_unexpected"), 0.0);
  EXPECT_EQ(NumberAt(json, "OK"), 3.0);
  const std::optional<double> reconnects = NumberAt(json, "reconnects");
  ASSERT_TRUE(reconnects.has_value());
  EXPECT_GE(*reconnects, 3.0);                          // each session resumed at least once
  EXPECT_EQ((*second)->server().active_sessions(), 0);  // closed there
}

TEST(LoadtestCommand, RefusesServersOffThisMachineAndUnboundedRuns) {
  const std::string dir = ::testing::TempDir();
  EXPECT_EQ(RunCli("loadtest --server 192.0.2.1:50051 --quiet", dir + "/loadtest_remote.out"), 2);
  EXPECT_THAT(ReadWholeFile(dir + "/loadtest_remote.out.err"), HasSubstr("this machine"));
  EXPECT_EQ(RunCli("loadtest --sessions 100000 --quiet", dir + "/loadtest_many.out"), 2);
  EXPECT_EQ(RunCli("loadtest --duration_s 1e9 --quiet", dir + "/loadtest_long.out"), 2);
}

}  // namespace
}  // namespace mocap::testing
