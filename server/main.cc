// mocap-refine-server: parses flags, starts RefinerServer, drains on
// SIGTERM/SIGINT and exits 0. Logs are JSON lines on stderr.
#include <pthread.h>
#include <signal.h>
#include <sys/resource.h>

#include <cstdio>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/synchronization/mutex.h"
#include "core/motion/coordinate_limits.h"
#include "server/command_line.h"
#include "server/json_logger.h"
#include "server/refiner_server.h"

ABSL_FLAG(std::string, listen, "127.0.0.1:50051", "HOST:PORT to serve on (port 0: any free port)");
ABSL_FLAG(std::string, health_listen, "",
          "HOST:PORT of an extra plaintext port for grpc.health.v1 probes; empty = none");
ABSL_FLAG(int, workers, 0,
          "refinement worker threads (and as many at low priority for frames beyond their rate "
          "bound); 0 = one per core");
ABSL_FLAG(bool, inline_cheap_sessions, true,
          "refine a cheap session's frames (no DE) on the gRPC thread that read them; false = "
          "every frame on the workers");
ABSL_FLAG(int, completion_queue_threads, 2,
          "serve the Refiner and health services on gRPC's completion-queue API with this many "
          "polling threads, each reacting to what it polls (no hand-off to gRPC's callback "
          "threads); 0 = gRPC's callback API");
ABSL_FLAG(int, max_sessions, 256, "open sessions; beyond it new streams get RESOURCE_EXHAUSTED");
ABSL_FLAG(int, inbox_frames, 64, "frames buffered per session before the server stops reading");
ABSL_FLAG(int, outbox_messages, 64, "responses buffered per session before its worker pauses");
ABSL_FLAG(int, max_message_bytes, 1 << 20, "largest request or response message, bytes");
ABSL_FLAG(int, inbox_bytes, 256 << 10, "bytes of frames buffered per session before reading stops");
ABSL_FLAG(int, outbox_bytes, 1 << 20,
          "bytes of responses buffered per session before its worker pauses");
ABSL_FLAG(int, max_checkpoint_bytes_per_frame, 16 << 10,
          "checkpoint bytes per refined frame a session may cost; a smaller checkpoint interval "
          "is refused at open");
ABSL_FLAG(int, max_checkpoint_bytes, 512 << 10,
          "largest checkpoint an admitted session may make (capped at --max_message_bytes); a "
          "set-up whose worst case is larger is refused at open");
ABSL_FLAG(double, open_timeout_s, 10.0,
          "a stream that sends no SessionOpen within this ends DEADLINE_EXCEEDED; 0 = never");
ABSL_FLAG(
    double, idle_timeout_s, 300.0,
    "a stream on which nothing is read or written for this ends DEADLINE_EXCEEDED; 0 = never");
ABSL_FLAG(double, keepalive_time_s, 60.0, "HTTP/2 ping on a connection quiet for this long");
ABSL_FLAG(double, keepalive_timeout_s, 20.0, "a ping unanswered this long closes the connection");
ABSL_FLAG(double, max_connection_idle_s, 300.0,
          "a connection without any call for this long is closed (GOAWAY)");
ABSL_FLAG(double, handshake_timeout_s, 10.0,
          "a connection that has not finished its TLS/HTTP/2 handshake within this is closed");
ABSL_FLAG(double, listener_check_interval_s, 5.0,
          "how often the server connects to its own gRPC port; 3 failures in a row = NOT_SERVING; "
          "0 = never");
ABSL_FLAG(int, max_streams_per_connection, 128,
          "concurrent streams per TCP connection (HTTP/2 MAX_CONCURRENT_STREAMS)");
ABSL_FLAG(int, http2_stream_window_bytes, 64 << 10,
          "per-stream HTTP/2 receive window, bytes (fixed: no BDP probing)");
ABSL_FLAG(double, frame_rate_factor, 1.5,
          "a session's frames beyond this many times its nominal_rate_hz per second (after a "
          "burst, --frame_burst_s) are served after the sessions within their rate; 0 = no bound");
ABSL_FLAG(double, frame_burst_s, 2.0,
          "seconds of a session's nominal rate it may send at once within its frame-rate bound "
          "(a reconnect's resent frames, jitter)");
ABSL_FLAG(int64_t, session_memory_budget_bytes, int64_t{400} << 20,
          "bytes all open sessions may hold together (each is charged what it can hold at "
          "worst); a SessionOpen beyond it gets RESOURCE_EXHAUSTED; 0 = none");
ABSL_FLAG(std::string, default_method, "default", "method for METHOD_UNSPECIFIED (a CLI name)");
ABSL_FLAG(uint32_t, checkpoint_interval_frames, 300,
          "frames between checkpoints when the client does not choose; 0 = only on drain");
ABSL_FLAG(double, max_abs_coordinate_m, mocap::motion::kMaxAbsCoordinateM,
          "a coordinate beyond this (metres) makes the joint missing for that frame");
ABSL_FLAG(std::string, tls_cert, "", "PEM server certificate chain (enables TLS with --tls_key)");
ABSL_FLAG(std::string, tls_key, "", "PEM server private key");
ABSL_FLAG(std::string, tls_client_ca, "",
          "PEM CA bundle; clients must present a certificate it signed (mutual TLS)");
ABSL_FLAG(std::string, auth_tokens_file, "",
          "file with one bearer token per line; calls need 'authorization: Bearer <token>'");
ABSL_FLAG(std::string, checkpoint_key_file, "",
          "file with the HMAC-SHA256 key of checkpoints (>= 32 bytes), the same on every replica; "
          "empty = checkpoints are not authenticated");
ABSL_FLAG(std::string, metrics_address, "",
          "HOST:PORT for the Prometheus /metrics endpoint; empty = none");
ABSL_FLAG(int, metrics_threads, 4, "threads serving /metrics");
ABSL_FLAG(double, metrics_request_timeout_s, 2.0,
          "a /metrics connection that sends no complete request within this is dropped");
ABSL_FLAG(double, drain_timeout_s, 10.0,
          "seconds from SIGTERM until open calls are cancelled and the server exits");

int main(int argc, char** argv) {
  constexpr const char* kUsage =
      "mocap-refine-server [flags]: refines depth-sensor motion capture streamed over gRPC";
  absl::SetProgramUsageMessage(kUsage);
  if (mocap::server::HelpRequested(argc, argv)) {
    std::fputs(mocap::server::FlagsHelp(kUsage).c_str(), stdout);
    return 0;
  }
  if (absl::Status names = mocap::server::CheckFlagNames(argc, argv); !names.ok()) {
    std::fprintf(stderr, "mocap-refine-server: %s\n", std::string(names.message()).c_str());
    return 2;
  }
  absl::ParseCommandLine(argc, argv);
  if (absl::Status valid = mocap::server::CheckListenFlags(absl::GetFlag(FLAGS_listen),
                                                           absl::GetFlag(FLAGS_health_listen),
                                                           absl::GetFlag(FLAGS_metrics_address));
      !valid.ok()) {
    std::fprintf(stderr, "mocap-refine-server: %s\n", std::string(valid.message()).c_str());
    return 2;
  }
  // Debian's absl checks every Mutex acquisition for lock-order cycles
  // (GraphCycles, ~2 % of the server's CPU under load); the lock order is
  // fixed by design (session_stream.h, refiner_service.cc), so skip it.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);

  // Block the stop signals before any thread exists, so every thread
  // inherits the mask and only sigwait below sees them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  mocap::server::JsonLogger logger(stderr);
  // Every connection is a descriptor: with a low soft limit (often 1024)
  // accept fails with EMFILE long before the hard limit allows.
  if (rlimit nofile{}; getrlimit(RLIMIT_NOFILE, &nofile) == 0) {
    const rlim_t before = nofile.rlim_cur;
    nofile.rlim_cur = nofile.rlim_max;
    const bool raised = before == nofile.rlim_max || setrlimit(RLIMIT_NOFILE, &nofile) == 0;
    logger.Info("file_descriptor_limit", "",
                {{"soft_before", static_cast<uint64_t>(before)},
                 {"soft", static_cast<uint64_t>(raised ? nofile.rlim_max : before)},
                 {"hard", static_cast<uint64_t>(nofile.rlim_max)}});
  }
  mocap::server::ServerOptions options;
  options.listen_address = absl::GetFlag(FLAGS_listen);
  options.health_listen_address = absl::GetFlag(FLAGS_health_listen);
  options.workers = absl::GetFlag(FLAGS_workers);
  options.inline_cheap_sessions = absl::GetFlag(FLAGS_inline_cheap_sessions);
  options.completion_queue_threads = absl::GetFlag(FLAGS_completion_queue_threads);
  options.max_sessions = absl::GetFlag(FLAGS_max_sessions);
  options.inbox_capacity = absl::GetFlag(FLAGS_inbox_frames);
  options.outbox_capacity = absl::GetFlag(FLAGS_outbox_messages);
  options.max_message_bytes = absl::GetFlag(FLAGS_max_message_bytes);
  options.inbox_bytes = absl::GetFlag(FLAGS_inbox_bytes);
  options.outbox_bytes = absl::GetFlag(FLAGS_outbox_bytes);
  options.max_checkpoint_bytes_per_frame = absl::GetFlag(FLAGS_max_checkpoint_bytes_per_frame);
  options.max_checkpoint_bytes = absl::GetFlag(FLAGS_max_checkpoint_bytes);
  options.open_timeout_s = absl::GetFlag(FLAGS_open_timeout_s);
  options.idle_timeout_s = absl::GetFlag(FLAGS_idle_timeout_s);
  options.keepalive_time_s = absl::GetFlag(FLAGS_keepalive_time_s);
  options.keepalive_timeout_s = absl::GetFlag(FLAGS_keepalive_timeout_s);
  options.max_streams_per_connection = absl::GetFlag(FLAGS_max_streams_per_connection);
  options.max_connection_idle_s = absl::GetFlag(FLAGS_max_connection_idle_s);
  options.handshake_timeout_s = absl::GetFlag(FLAGS_handshake_timeout_s);
  options.listener_check_interval_s = absl::GetFlag(FLAGS_listener_check_interval_s);
  options.http2_stream_window_bytes = absl::GetFlag(FLAGS_http2_stream_window_bytes);
  options.frame_rate_factor = absl::GetFlag(FLAGS_frame_rate_factor);
  options.frame_burst_s = absl::GetFlag(FLAGS_frame_burst_s);
  options.session_memory_budget_bytes = absl::GetFlag(FLAGS_session_memory_budget_bytes);
  options.default_method = absl::GetFlag(FLAGS_default_method);
  options.checkpoint_interval_frames = absl::GetFlag(FLAGS_checkpoint_interval_frames);
  options.max_abs_coordinate_m = absl::GetFlag(FLAGS_max_abs_coordinate_m);
  options.tls_cert_file = absl::GetFlag(FLAGS_tls_cert);
  options.tls_key_file = absl::GetFlag(FLAGS_tls_key);
  options.tls_client_ca_file = absl::GetFlag(FLAGS_tls_client_ca);
  options.auth_tokens_file = absl::GetFlag(FLAGS_auth_tokens_file);
  options.checkpoint_key_file = absl::GetFlag(FLAGS_checkpoint_key_file);
  options.metrics_address = absl::GetFlag(FLAGS_metrics_address);
  options.metrics_threads = absl::GetFlag(FLAGS_metrics_threads);
  options.metrics_request_timeout_s = absl::GetFlag(FLAGS_metrics_request_timeout_s);
  options.drain_timeout_s = absl::GetFlag(FLAGS_drain_timeout_s);

  absl::StatusOr<std::unique_ptr<mocap::server::RefinerServer>> server =
      mocap::server::RefinerServer::Start(options, &logger);
  if (!server.ok()) {
    logger.Error("server_failed", "",
                 {{"status", absl::StatusCodeToString(server.status().code())},
                  {"message", std::string(server.status().message())}});
    return 1;
  }

  int signal_number = 0;
  sigwait(&stop_signals, &signal_number);
  logger.Info("signal_received", "", {{"signal", signal_number == SIGTERM ? "SIGTERM" : "SIGINT"}});
  (*server)->Drain();
  return 0;
}
