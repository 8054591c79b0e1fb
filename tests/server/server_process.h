// Real server processes for tests: a child process with its output in a log
// file, and mocap-refine-server on 127.0.0.1 watched only from outside
// (/metrics, /proc/<pid>, its JSON log). Shared by the *_process_test suites.
//
//   Server server("name", {"--open_timeout_s=1"});
//   ASSERT_GT(server.port(), 0);
//   auto stub = v1::Refiner::NewStub(server.Channel());
//   server.Metric("mocap_active_sessions");   // 0
#ifndef MOCAP_TESTS_SERVER_SERVER_PROCESS_H_
#define MOCAP_TESTS_SERVER_SERVER_PROCESS_H_

#include <sys/types.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/time/time.h"
#include "grpcpp/channel.h"

namespace mocap::testing {

std::string ReadFile(const std::string& path);

// Polls `done` every 10 ms until it holds or `timeout` passes.
bool WaitUntil(const std::function<bool()>& done, absl::Duration timeout);

// An integer field `"name":N` of the first log line holding `event` (0 if none).
int LoggedInt(const std::string& log, const std::string& event, const std::string& name);

// A child process, stdout and stderr into a log file; SIGKILLed if still
// running when destroyed. nofile_limit, when set, becomes the child's
// RLIMIT_NOFILE before exec: {soft, hard}.
class Process {
 public:
  Process(const std::string& binary, std::vector<std::string> args, const std::string& log_path,
          std::optional<std::pair<uint64_t, uint64_t>> nofile_limit = std::nullopt);
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process();

  pid_t pid() const { return pid_; }
  void Signal(int signal_number);
  // The waitpid status once it has exited, waiting up to timeout.
  std::optional<int> Wait(absl::Duration timeout);
  bool ExitedZero(absl::Duration timeout);
  std::string log() const { return ReadFile(log_path_); }

 private:
  std::string log_path_;
  pid_t pid_ = -1;
  std::optional<int> status_;
};

// mocap-refine-server on 127.0.0.1 with /metrics, both on free ports, two
// workers and extra_flags; the log is TempDir()/server_<name>.log.
class Server {
 public:
  explicit Server(const std::string& name, std::vector<std::string> extra_flags = {},
                  std::optional<std::pair<uint64_t, uint64_t>> nofile_limit = std::nullopt);

  int port() const { return port_; }
  int metrics_port() const { return metrics_port_; }
  std::string address() const;
  Process& process() { return *process_; }
  // A channel with a TCP connection of its own (as another client would
  // have; gRPC otherwise shares one connection between channels).
  std::shared_ptr<grpc::Channel> Channel() const;

  // The sum of a metric's samples (all label sets, or those whose labels
  // contain `labels`, e.g. `outcome="ok"`) on /metrics; nullopt if the
  // endpoint did not answer or the metric is absent.
  std::optional<double> Metric(const std::string& name, const std::string& labels = "") const;
  bool ActiveSessionsBecome(double n, absl::Duration timeout) const;

  // Resident set size (kB) and open descriptors of the server process.
  int64_t RssKb() const;
  int OpenFds() const;

 private:
  std::unique_ptr<Process> process_;
  int port_ = 0;
  int metrics_port_ = 0;
};

}  // namespace mocap::testing

#endif  // MOCAP_TESTS_SERVER_SERVER_PROCESS_H_
