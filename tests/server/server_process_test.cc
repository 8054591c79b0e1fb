// mocap-refine-server as a process: it logs JSON lines, and SIGTERM with open
// streams gives each a final checkpoint, then UNAVAILABLE, and exit 0 within
// the drain deadline.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "grpcpp/client_context.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "gtest/gtest.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "proto/wire/session_config.h"
#include "tests/server/grpc_probe.h"
#include "tests/server/test_server.h"

#ifndef MOCAP_SERVER_BINARY
#error "MOCAP_SERVER_BINARY must name the mocap-refine-server executable"
#endif

namespace mocap::testing {
namespace {

using ::testing::HasSubstr;

// The server process with its stderr read line by line on a thread.
class ServerProcess {
 public:
  explicit ServerProcess(std::vector<std::string> args) {
    // Everything the child needs is built before fork: after it, only
    // async-signal-safe calls until exec.
    std::string binary = MOCAP_SERVER_BINARY;
    std::vector<char*> argv;
    argv.push_back(binary.data());
    for (std::string& arg : args) argv.push_back(arg.data());
    argv.push_back(nullptr);
    int fds[2];
    EXPECT_EQ(::pipe(fds), 0);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(fds[1], STDERR_FILENO);
      ::close(fds[0]);
      ::close(fds[1]);
      ::execv(binary.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(fds[1]);
    reader_ = std::thread([this, fd = fds[0]] {
      std::string partial;
      char buffer[1024];
      ssize_t n = 0;
      while ((n = ::read(fd, buffer, sizeof(buffer))) > 0) {
        partial.append(buffer, n);
        size_t newline = 0;
        while ((newline = partial.find('\n')) != std::string::npos) {
          absl::MutexLock lock(&mutex_);
          lines_.push_back(partial.substr(0, newline));
          partial.erase(0, newline + 1);
        }
      }
      ::close(fd);
    });
  }
  ~ServerProcess() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (reader_.joinable()) reader_.join();
  }

  // The port from the server_started log line (0 if it never came).
  int WaitForPort() {
    const absl::Time deadline = absl::Now() + absl::Seconds(20);
    while (absl::Now() < deadline) {
      for (const std::string& line : lines()) {
        if (!absl::StrContains(line, "\"event\":\"server_started\"")) continue;
        const size_t at = line.find("\"port\":");
        int port = 0;
        const size_t end = line.find(',', at);
        if (at != std::string::npos && absl::SimpleAtoi(line.substr(at + 7, end - at - 7), &port)) {
          return port;
        }
      }
      absl::SleepFor(absl::Milliseconds(5));
    }
    return 0;
  }

  // The exit status once the process has ended, waiting up to timeout.
  std::optional<int> WaitForExit(absl::Duration timeout) {
    const absl::Time deadline = absl::Now() + timeout;
    while (absl::Now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        if (reader_.joinable()) reader_.join();  // every line the process wrote
        return status;
      }
      absl::SleepFor(absl::Milliseconds(5));
    }
    return std::nullopt;
  }

  void Signal(int signal_number) { ::kill(pid_, signal_number); }

  std::vector<std::string> lines() {
    absl::MutexLock lock(&mutex_);
    return lines_;
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
  std::thread reader_;
  absl::Mutex mutex_;
  std::vector<std::string> lines_ ABSL_GUARDED_BY(mutex_);
};

TEST(ServerProcess, SigtermDrainsOpenStreamsAndExitsZero) {
  constexpr double kDrainTimeoutS = 5.0;
  ServerProcess process(
      {"--listen=127.0.0.1:0", "--workers=2", absl::StrCat("--drain_timeout_s=", kDrainTimeoutS)});
  const int port = process.WaitForPort();
  ASSERT_GT(port, 0) << "no server_started line";
  auto channel =
      grpc::CreateChannel(absl::StrCat("127.0.0.1:", port), grpc::InsecureChannelCredentials());
  auto stub = v1::Refiner::NewStub(channel);
  const std::vector<v1::Frame> frames = WalkFrames("lower6", 0.3, 30.0, 21);

  constexpr int kStreams = 3;
  std::vector<std::unique_ptr<grpc::ClientContext>> contexts;
  std::vector<std::unique_ptr<grpc::ClientReaderWriter<v1::RefineRequest, v1::RefineResponse>>>
      streams;
  for (int i = 0; i < kStreams; ++i) {
    contexts.push_back(std::make_unique<grpc::ClientContext>());
    contexts.back()->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    streams.push_back(stub->Refine(contexts.back().get()));
    ASSERT_TRUE(streams.back()->Write(OpenRequest("lower6", "tkf")));
    v1::RefineResponse response;
    ASSERT_TRUE(streams.back()->Read(&response));
    ASSERT_TRUE(response.has_opened());
    for (int k = 0; k <= i; ++k) {  // stream i has refined frames 1..i+1
      ASSERT_TRUE(streams.back()->Write(FrameRequest(frames[k])));
      ASSERT_TRUE(streams.back()->Read(&response));
      ASSERT_TRUE(response.has_result());
    }
  }

  const absl::Time signalled = absl::Now();
  process.Signal(SIGTERM);
  for (int i = 0; i < kStreams; ++i) {
    SCOPED_TRACE(absl::StrCat("stream ", i));
    std::vector<v1::RefineResponse> rest;
    v1::RefineResponse response;
    while (streams[i]->Read(&response)) rest.push_back(response);
    const grpc::Status status = streams[i]->Finish();
    ASSERT_EQ(rest.size(), 1u);
    ASSERT_TRUE(rest[0].has_checkpoint());
    EXPECT_EQ(rest[0].checkpoint().last_sequence(), static_cast<uint64_t>(i + 1));
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE) << status.error_message();
  }
  const std::optional<int> exit_status = process.WaitForExit(absl::Seconds(kDrainTimeoutS + 10.0));
  ASSERT_TRUE(exit_status.has_value()) << "the server did not exit";
  EXPECT_TRUE(WIFEXITED(*exit_status));
  EXPECT_EQ(WEXITSTATUS(*exit_status), 0);
  // Every session finished at once, so the server did not wait for the drain
  // deadline even though the clients keep their finished streams around.
  EXPECT_LT(absl::Now() - signalled, absl::Seconds(kDrainTimeoutS));

  const std::vector<std::string> lines = process.lines();
  ASSERT_FALSE(lines.empty());
  bool stopped_in_time = false;
  for (const std::string& line : lines) {
    EXPECT_TRUE(absl::StartsWith(line, "{\"time\":\"") && absl::EndsWith(line, "}")) << line;
    if (absl::StrContains(line, "\"event\":\"server_stopped\"") &&
        absl::StrContains(line, "\"sessions_finished_in_time\":true")) {
      stopped_in_time = true;
    }
  }
  EXPECT_TRUE(stopped_in_time);
}

TEST(ServerProcess, BadFlagsFailWithAClearLogLine) {
  ServerProcess process({"--listen=127.0.0.1:0", "--default_method=fastest"});
  const std::optional<int> exit_status = process.WaitForExit(absl::Seconds(20));
  ASSERT_TRUE(exit_status.has_value());
  EXPECT_EQ(WEXITSTATUS(*exit_status), 1);
  const std::vector<std::string> lines = process.lines();
  ASSERT_FALSE(lines.empty());
  EXPECT_THAT(lines.back(), HasSubstr("\"event\":\"server_failed\""));
  EXPECT_THAT(lines.back(), HasSubstr("default_method"));
}

}  // namespace
}  // namespace mocap::testing
