// Zero-loss failover with real processes on loopback: mocap-refine-server
// replicas are SIGKILLed, restarted and drained under a live `mocap-refine
// stream`, and under 50 resuming sessions; the outputs are those of an
// uninterrupted run, byte for byte.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "client/lib/resuming_session.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "proto/wire/frame_conversion.h"
#include "proto/wire/session_config.h"
#include "tests/server/test_server.h"
#include "tests/testing/command_line.h"

#ifndef MOCAP_SERVER_BINARY
#error "MOCAP_SERVER_BINARY must name the mocap-refine-server executable"
#endif
#ifndef MOCAP_CLI_BINARY
#error "MOCAP_CLI_BINARY must name the mocap-refine executable"
#endif

namespace mocap::testing {
namespace {

// A child process running `binary args...`, stdout and stderr to log_path.
class Child {
 public:
  Child(const std::string& binary, std::vector<std::string> args, const std::string& log_path)
      : log_path_(log_path) {
    std::string program = binary;
    std::vector<char*> argv{program.data()};
    for (std::string& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    std::string log = log_path;
    std::remove(log.c_str());  // no stale lines of an earlier run (the port!) before the child's
    pid_ = ::fork();
    if (pid_ == 0) {
      FILE* out = std::freopen(log.c_str(), "w", stderr);
      if (out == nullptr) ::_exit(126);
      ::dup2(STDERR_FILENO, STDOUT_FILENO);
      ::execv(program.c_str(), argv.data());
      ::_exit(127);
    }
  }
  ~Child() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  void Signal(int signal_number) { ::kill(pid_, signal_number); }
  // Exit status (waitpid form), waiting up to timeout.
  std::optional<int> Wait(absl::Duration timeout) {
    const absl::Time deadline = absl::Now() + timeout;
    while (absl::Now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        return status;
      }
      absl::SleepFor(absl::Milliseconds(5));
    }
    return std::nullopt;
  }
  void Kill() {
    Signal(SIGKILL);
    Wait(absl::Seconds(10));
  }
  std::string log() const { return ReadWholeFile(log_path_); }

 private:
  std::string log_path_;
  pid_t pid_ = -1;
  bool exited_ = false;
};

// A server replica; port 0 picks a free port, read from its server_started line.
class Replica {
 public:
  Replica(const std::string& name, int port) {
    static int started = 0;
    std::vector<std::string> flags{absl::StrCat("--listen=127.0.0.1:", port), "--workers=2",
                                   "--drain_timeout_s=5"};
    if (const std::optional<int> threads = TestCompletionQueueThreads(); threads.has_value()) {
      flags.push_back(absl::StrCat("--completion_queue_threads=", *threads));
    }
    child_ = std::make_unique<Child>(
        MOCAP_SERVER_BINARY, std::move(flags),
        absl::StrCat(::testing::TempDir(), "/replica_", name, "_", ++started, ".log"));
    const absl::Time deadline = absl::Now() + absl::Seconds(20);
    while (absl::Now() < deadline && port_ == 0) {
      const std::string log = child_->log();
      const size_t line = log.find("\"event\":\"server_started\"");
      const size_t at = line == std::string::npos ? line : log.find("\"port\":", line);
      if (at != std::string::npos) {
        const size_t end = log.find_first_of(",}", at);
        if (!absl::SimpleAtoi(log.substr(at + 7, end - at - 7), &port_)) port_ = 0;
      }
      if (port_ == 0) absl::SleepFor(absl::Milliseconds(10));
    }
    EXPECT_GT(port_, 0) << child_->log();
  }
  int port() const { return port_; }
  std::string address() const { return absl::StrCat("127.0.0.1:", port_); }
  Child& process() { return *child_; }

 private:
  std::unique_ptr<Child> child_;
  int port_ = 0;
};

std::string StreamArgs(const std::string& servers, const std::string& out) {
  return absl::StrCat(
      "stream --server ", servers,
      " --input synthetic:4 --rate 30 --noise dmocap --seed 7 --method default --lag_ms 200",
      " --checkpoint_interval_frames 10 --connect_timeout_s 1 --quiet --output ", out,
      ".csv --angles_output ", out, "_angles.csv");
}

std::vector<std::string> Split(const std::string& args) {
  std::vector<std::string> out;
  std::istringstream in(args);
  for (std::string word; in >> word;) out.push_back(word);
  return out;
}

// The property of issue 8: a paced 4 s stream whose servers are SIGKILLed,
// restarted on the same port and drained writes the files of a run nothing
// interrupted.
TEST(FailoverProcess, InterruptedStreamWritesTheUninterruptedRunsFiles) {
  const std::string dir = ::testing::TempDir();
  {
    Replica only("reference", 0);
    ASSERT_GT(only.port(), 0);
    Child cli(MOCAP_CLI_BINARY,
              Split(StreamArgs(only.address(), dir + "/failover_ref") + " --as_fast_as_possible"),
              dir + "/failover_ref.out");
    const std::optional<int> status = cli.Wait(absl::Seconds(60));
    ASSERT_TRUE(status.has_value() && WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << cli.log();
  }
  auto a = std::make_unique<Replica>("a", 0);
  auto b = std::make_unique<Replica>("b", 0);
  ASSERT_GT(a->port(), 0);
  ASSERT_GT(b->port(), 0);
  const int port_a = a->port(), port_b = b->port();
  Child cli(MOCAP_CLI_BINARY,
            Split(StreamArgs(a->address() + "," + b->address(), dir + "/failover_cut")),
            dir + "/failover_cut.out");
  // The paced stream lasts 4 s; three interruptions of three kinds.
  absl::SleepFor(absl::Milliseconds(900));
  a->process().Kill();                         // SIGKILL: the client moves to b
  a = std::make_unique<Replica>("a", port_a);  // a replica comes back on a's port
  absl::SleepFor(absl::Milliseconds(900));
  b->process().Kill();  // SIGKILL again: back to a
  b = std::make_unique<Replica>("b", port_b);
  absl::SleepFor(absl::Milliseconds(900));
  a->process().Signal(SIGTERM);  // drain: final checkpoint, UNAVAILABLE, on to b
  const std::optional<int> status = cli.Wait(absl::Seconds(60));
  ASSERT_TRUE(status.has_value() && WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << cli.log();
  // How many of the three interruptions hit the stream depends on the
  // machine's speed (a fast client may be between servers); at least one does.
  EXPECT_THAT(cli.log(), ::testing::HasSubstr("time(s) from checkpoints"));
  for (const std::string suffix : {".csv", "_angles.csv"}) {
    const std::string expected = ReadWholeFile(dir + "/failover_ref" + suffix);
    ASSERT_FALSE(expected.empty());
    EXPECT_TRUE(ReadWholeFile(dir + "/failover_cut" + suffix) == expected) << suffix;
  }
}

// SIGTERM with 50 open sessions: every one resumes on the other replica and
// delivers exactly the in-process refiner's results, each sequence once.
TEST(FailoverProcess, DrainWithFiftyOpenSessionsResumesThemAllElsewhere) {
  Replica a("drain_a", 0), b("drain_b", 0);
  ASSERT_GT(a.port(), 0);
  ASSERT_GT(b.port(), 0);
  constexpr int kSessions = 50;
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 1.0, 30.0, 12);
  client::SessionOptions options;
  options.skeleton = "lower6";
  options.refiner.method = pipeline::Method::kTobit;
  options.checkpoint_interval_frames = 8;
  const std::vector<v1::RefinedFrame> expected =
      ReferenceResults(wire::SessionOpenToProto(options.skeleton, options.refiner, 0), frames, {});
  client::ConnectionOptions connection;
  connection.server = a.address() + "," + b.address();
  struct Run {
    absl::Mutex mutex;
    std::vector<v1::RefinedFrame> results;
    std::unique_ptr<client::ResumingSession> session;
  };
  std::vector<std::unique_ptr<Run>> runs;
  for (int i = 0; i < kSessions; ++i) {
    runs.push_back(std::make_unique<Run>());
    Run* run = runs.back().get();
    absl::StatusOr<std::unique_ptr<client::ResumingSession>> session =
        client::ResumingSession::Open(connection, {}, options,
                                      [run](const v1::RefineResponse& response) {
                                        absl::MutexLock lock(&run->mutex);
                                        if (response.has_result()) {
                                          run->results.push_back(response.result());
                                        }
                                      });
    ASSERT_TRUE(session.ok()) << session.status();
    run->session = *std::move(session);
  }
  const size_t half = frames.size() / 2;
  for (auto& run : runs) {
    for (size_t k = 0; k < half; ++k) ASSERT_TRUE(run->session->Send(frames[k]).ok());
  }
  a.process().Signal(SIGTERM);
  // The rest is sent once A has begun its drain (it has taken every open
  // stream then): a session that sent everything and closed before the
  // signal was handled would finish on A and never resume (bounded wait).
  const absl::Time give_up = absl::Now() + absl::Seconds(10);
  while (a.process().log().find("\"drain_started\"") == std::string::npos && absl::Now() < give_up)
    absl::SleepFor(absl::Milliseconds(5));
  ASSERT_NE(a.process().log().find("\"drain_started\""), std::string::npos) << a.process().log();
  for (auto& run : runs) {
    for (size_t k = half; k < frames.size(); ++k) {
      const absl::Status sent = run->session->Send(frames[k]);
      ASSERT_TRUE(sent.ok()) << sent;
    }
    const absl::Status closed = run->session->Close();
    ASSERT_TRUE(closed.ok()) << closed;
  }
  const std::optional<int> exit_status = a.process().Wait(absl::Seconds(20));
  ASSERT_TRUE(exit_status.has_value());
  EXPECT_EQ(WEXITSTATUS(*exit_status), 0);
  for (int i = 0; i < kSessions; ++i) {
    SCOPED_TRACE(i);
    EXPECT_GE(runs[i]->session->reconnects(), 1);
    EXPECT_EQ(runs[i]->session->server(), b.address());
    absl::MutexLock lock(&runs[i]->mutex);
    ASSERT_EQ(runs[i]->results.size(), expected.size());
    for (size_t k = 0; k < expected.size(); ++k) {
      EXPECT_TRUE(SameRefinedValues(runs[i]->results[k], expected[k])) << k;
    }
  }
}

}  // namespace
}  // namespace mocap::testing
