#include "tests/server/server_process.h"

#include <dirent.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/clock.h"
#include "grpcpp/create_channel.h"
#include "grpcpp/security/credentials.h"
#include "grpcpp/support/channel_arguments.h"
#include "gtest/gtest.h"
#include "tests/server/grpc_probe.h"
#include "tests/server/test_server.h"

#ifndef MOCAP_SERVER_BINARY
#error "MOCAP_SERVER_BINARY must name the mocap-refine-server executable"
#endif

namespace mocap::testing {

std::string ReadFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  std::ostringstream contents;
  contents << file.rdbuf();
  return contents.str();
}

bool WaitUntil(const std::function<bool()>& done, absl::Duration timeout) {
  const absl::Time deadline = absl::Now() + timeout;
  while (absl::Now() < deadline) {
    if (done()) return true;
    absl::SleepFor(absl::Milliseconds(10));
  }
  return done();
}

int LoggedInt(const std::string& log, const std::string& event, const std::string& name) {
  for (absl::string_view line : absl::StrSplit(log, '\n')) {
    if (!absl::StrContains(line, absl::StrCat("\"event\":\"", event, "\""))) continue;
    const size_t at = line.find(absl::StrCat("\"", name, "\":"));
    if (at == absl::string_view::npos) return 0;
    const size_t begin = at + name.size() + 3;
    const size_t end = line.find_first_of(",}", begin);
    int value = 0;
    return absl::SimpleAtoi(line.substr(begin, end - begin), &value) ? value : 0;
  }
  return 0;
}

Process::Process(const std::string& binary, std::vector<std::string> args,
                 const std::string& log_path,
                 std::optional<std::pair<uint64_t, uint64_t>> nofile_limit)
    : log_path_(log_path) {
  // Built before fork: the child only makes async-signal-safe calls until exec.
  std::string program = binary;
  std::vector<char*> argv{program.data()};
  for (std::string& arg : args) argv.push_back(arg.data());
  argv.push_back(nullptr);
  std::remove(log_path.c_str());
  std::string log = log_path;
  rlimit nofile{};
  if (nofile_limit.has_value()) {
    nofile.rlim_cur = nofile_limit->first;
    nofile.rlim_max = nofile_limit->second;
  }
  pid_ = ::fork();
  if (pid_ == 0) {
    if (nofile_limit.has_value() && ::setrlimit(RLIMIT_NOFILE, &nofile) != 0) ::_exit(125);
    if (std::freopen(log.c_str(), "w", stderr) == nullptr) ::_exit(126);
    ::dup2(STDERR_FILENO, STDOUT_FILENO);
    ::execv(program.c_str(), argv.data());
    ::_exit(127);
  }
}

Process::~Process() {
  if (pid_ > 0 && !status_.has_value()) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
}

void Process::Signal(int signal_number) { ::kill(pid_, signal_number); }

std::optional<int> Process::Wait(absl::Duration timeout) {
  WaitUntil(
      [this] {
        int status = 0;
        if (!status_.has_value() && ::waitpid(pid_, &status, WNOHANG) == pid_) status_ = status;
        return status_.has_value();
      },
      timeout);
  return status_;
}

bool Process::ExitedZero(absl::Duration timeout) {
  const std::optional<int> status = Wait(timeout);
  return status.has_value() && WIFEXITED(*status) && WEXITSTATUS(*status) == 0;
}

Server::Server(const std::string& name, std::vector<std::string> extra_flags,
               std::optional<std::pair<uint64_t, uint64_t>> nofile_limit) {
  std::vector<std::string> args = {"--listen=127.0.0.1:0", "--metrics_address=127.0.0.1:0",
                                   "--workers=2"};
  if (const std::optional<int> threads = TestCompletionQueueThreads(); threads.has_value()) {
    args.push_back(absl::StrCat("--completion_queue_threads=", *threads));
  }
  args.insert(args.end(), extra_flags.begin(), extra_flags.end());
  process_ = std::make_unique<Process>(MOCAP_SERVER_BINARY, std::move(args),
                                       absl::StrCat(::testing::TempDir(), "/server_", name, ".log"),
                                       nofile_limit);
  WaitUntil(
      [this] {
        const std::string log = process_->log();
        port_ = LoggedInt(log, "server_started", "port");
        metrics_port_ = LoggedInt(log, "server_started", "metrics_port");
        return port_ > 0 && metrics_port_ > 0;
      },
      absl::Seconds(20));
  EXPECT_GT(port_, 0) << process_->log();
  EXPECT_GT(metrics_port_, 0) << process_->log();
}

std::string Server::address() const { return absl::StrCat("127.0.0.1:", port_); }

std::shared_ptr<grpc::Channel> Server::Channel() const {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(address(), grpc::InsecureChannelCredentials(), args);
}

std::optional<double> Server::Metric(const std::string& name, const std::string& labels) const {
  absl::StatusOr<std::string> page = HttpGet(metrics_port_, "/metrics");
  if (!page.ok()) return std::nullopt;
  std::optional<double> sum;
  for (absl::string_view line : absl::StrSplit(*page, '\n')) {
    if (!absl::StartsWith(line, name)) continue;
    const absl::string_view rest = line.substr(name.size());
    if (rest.empty() || (rest[0] != ' ' && rest[0] != '{')) continue;  // another metric's prefix
    if (!labels.empty() && !absl::StrContains(rest.substr(0, rest.rfind(' ')), labels)) continue;
    double value = 0.0;
    if (absl::SimpleAtod(line.substr(line.rfind(' ') + 1), &value)) sum = sum.value_or(0) + value;
  }
  return sum;
}

bool Server::ActiveSessionsBecome(double n, absl::Duration timeout) const {
  return WaitUntil([&] { return Metric("mocap_active_sessions") == n; }, timeout);
}

int64_t Server::RssKb() const {
  std::ifstream status(absl::StrCat("/proc/", process_->pid(), "/status"));
  for (std::string line; std::getline(status, line);) {
    int64_t kb = 0;
    if (absl::StartsWith(line, "VmRSS:") &&
        absl::SimpleAtoi(absl::StripAsciiWhitespace(absl::StripSuffix(line.substr(6), "kB")),
                         &kb)) {
      return kb;
    }
  }
  return -1;
}

int Server::OpenFds() const {
  DIR* dir = ::opendir(absl::StrCat("/proc/", process_->pid(), "/fd").c_str());
  if (dir == nullptr) return -1;
  int count = 0;
  while (dirent* entry = ::readdir(dir)) {
    if (entry->d_name[0] != '.') ++count;
  }
  ::closedir(dir);
  return count;
}

}  // namespace mocap::testing
