// RefinerServer: mocap-refine-server as a library: the gRPC server with the
// Refiner service, grpc.health.v1, reflection, TLS / mutual TLS, bearer
// tokens, Prometheus metrics and the drain sequence. main.cc only parses
// flags and waits for a signal; tests start it in-process on 127.0.0.1:0.
//
// Drain (SIGTERM): stop admitting (new streams get UNAVAILABLE), health
// NOT_SERVING, every open stream gets a final Checkpoint then UNAVAILABLE;
// once every session has finished (or the drain deadline has passed)
// Shutdown, with a short grace when all finished and otherwise until the
// deadline, after which gRPC cancels what is left; then the workers stop and
// the metrics endpoint closes.
//
//   ServerOptions options;
//   options.listen_address = "127.0.0.1:0";
//   absl::StatusOr<std::unique_ptr<RefinerServer>> server = RefinerServer::Start(options, &log);
//   int port = (*server)->port();
//   (*server)->Drain();
#ifndef MOCAP_SERVER_REFINER_SERVER_H_
#define MOCAP_SERVER_REFINER_SERVER_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "core/motion/coordinate_limits.h"
#include "grpcpp/server.h"
#include "prometheus/exposer.h"
#include "server/completion_queue_server.h"
#include "server/json_logger.h"
#include "server/refiner_service.h"
#include "server/server_metrics.h"
#include "server/worker_pool.h"

namespace mocap::server {

struct ServerOptions {
  std::string listen_address = "127.0.0.1:50051";  // HOST:PORT; port 0 picks a free one
  // A second, plaintext port serving only grpc.health.v1 (for probes that
  // cannot do TLS); empty = none. With TLS on, Refiner calls there are refused.
  std::string health_listen_address;
  int workers = 0;  // refinement threads (and as many at nice 19: WorkerPool); 0 = one per core
  // Cheap sessions (no DE) run on gRPC's callback thread that read the frame
  // (session_stream.h has the rule); false: every frame goes to the workers.
  bool inline_cheap_sessions = true;
  // Refine on gRPC's completion-queue API with this many polling threads
  // (completion_queue_server.h); 0 = gRPC's callback API. Two: on the 2-core
  // machines of docs/benchmarks.md two threads carried the most sessions
  // ("The completion-queue server").
  int completion_queue_threads = 2;
  int max_sessions = 256;           // open sessions; beyond -> RESOURCE_EXHAUSTED
  int inbox_capacity = 64;          // frames buffered per session before reading stops
  int outbox_capacity = 64;         // responses buffered per session
  int max_message_bytes = 1 << 20;  // largest request or response message, bytes
  int inbox_bytes = 256 << 10;      // bytes of frames buffered per session
  int outbox_bytes = 1 << 20;       // bytes of responses buffered per session
  // Checkpoint bytes per refined frame a session may cost: a checkpoint
  // interval below (largest checkpoint / this) is refused at open.
  int max_checkpoint_bytes_per_frame = 16 << 10;
  // The largest checkpoint an admitted session may make (its worst case,
  // Session::WorstCaseCheckpointBytes; capped at max_message_bytes, as a
  // checkpoint is one message): a set-up above it is refused at open. It bounds a session's memory
  // (its window state, a checkpoint being encoded, one queued), docs/reliability.md.
  int max_checkpoint_bytes = 512 << 10;
  // A stream that sends no SessionOpen within this ends DEADLINE_EXCEEDED; 0 = never.
  double open_timeout_s = 10.0;
  // A stream on which nothing is read or written for this ends; 0 = never.
  double idle_timeout_s = 300.0;
  double keepalive_time_s = 60.0;        // server HTTP/2 pings on a quiet connection after this
  double keepalive_timeout_s = 20.0;     // no ping answer within this: the connection is closed
  int max_streams_per_connection = 128;  // HTTP/2 SETTINGS_MAX_CONCURRENT_STREAMS
  double max_connection_idle_s = 300.0;  // a connection without calls this long is closed
  double handshake_timeout_s = 10.0;     // a connection still handshaking after this is closed
  // Every this many seconds the server connects to its own gRPC port; three
  // failures in a row set health NOT_SERVING (until one succeeds): a listener
  // that stopped accepting (EMFILE) must not look healthy. 0 = no checks.
  double listener_check_interval_s = 5.0;
  // Per-stream HTTP/2 receive window (BDP probing off), bytes: what a stream
  // can have in flight towards the server beyond its inbox.
  int http2_stream_window_bytes = 64 << 10;
  // Frame-rate bound per session (FrameRateBound): frames beyond
  // frame_rate_factor · nominal_rate_hz per second, after a burst of
  // frame_burst_s seconds of frames, are served after the sessions within
  // their bound. 0 = no bound.
  double frame_rate_factor = 1.5;
  double frame_burst_s = 2.0;
  // What all open sessions may hold together (SessionMemoryBudget): a
  // SessionOpen whose charge would exceed it is RESOURCE_EXHAUSTED. 0 = none.
  // 400 MiB: 256 sessions charged up to 1.6 MB each (cmu21 without lag), or
  // 137 of the largest the default limits admit (3.06 MB); with the
  // process's own 20-40 MB under 512 MB (docs/reliability.md).
  int64_t session_memory_budget_bytes = int64_t{400} << 20;
  std::string default_method = "default";     // METHOD_UNSPECIFIED means this (a CLI name)
  uint32_t checkpoint_interval_frames = 300;  // periodic Checkpoint; 0 = only on drain
  double max_abs_coordinate_m = motion::kMaxAbsCoordinateM;  // beyond: joint missing, metres
  std::string tls_cert_file;       // PEM server certificate chain; with tls_key_file enables TLS
  std::string tls_key_file;        // PEM private key
  std::string tls_client_ca_file;  // PEM CA bundle: require and verify client certificates (mTLS)
  std::string auth_tokens_file;    // one bearer token per line; empty = no tokens required
  // The HMAC-SHA256 key of checkpoints, shared by the replicas (at least 32
  // bytes; a trailing newline is dropped); empty = checkpoints unauthenticated.
  std::string checkpoint_key_file;
  std::string metrics_address;             // HOST:PORT of the Prometheus endpoint; empty = none
  int metrics_threads = 4;                 // threads serving /metrics
  double metrics_request_timeout_s = 2.0;  // a connection silent this long is dropped
  double drain_timeout_s = 10.0;           // from drain start to forced Shutdown, seconds

  // INVALID_ARGUMENT naming the field.
  absl::Status Validate() const;
};

class RefinerServer final {
 public:
  // Not copyable or movable: gRPC and the reactors point into it.
  RefinerServer(const RefinerServer&) = delete;
  RefinerServer& operator=(const RefinerServer&) = delete;

  // Binds and starts serving. INVALID_ARGUMENT for bad options, NOT_FOUND for
  // unreadable certificate or token files, UNAVAILABLE when an address cannot
  // be bound. logger must outlive the server.
  static absl::StatusOr<std::unique_ptr<RefinerServer>> Start(const ServerOptions& options,
                                                              JsonLogger* logger);
  // Drain().
  ~RefinerServer();

  int port() const { return port_; }
  int health_port() const { return health_port_; }
  int metrics_port() const { return metrics_port_; }
  ServerMetrics& metrics() { return metrics_; }
  int active_sessions() const { return service_->active_sessions(); }

  // The first half of the drain: stop admitting, NOT_SERVING, ask every
  // open stream for its final checkpoint; returns at once. The drain
  // deadline counts from the first call. Idempotent and thread-safe.
  void StartDrain();
  // The whole drain sequence of the header (StartDrain first if needed);
  // returns when the server has stopped. Idempotent and thread-safe.
  void Drain();

 private:
  RefinerServer(const ServerOptions& options, JsonLogger* logger, ServiceOptions service_options);
  // Whether the gRPC port's process takes a new connection: a TCP connect
  // succeeds and the server answers (within 2 s each) the HTTP/2 client
  // preface sent on it with its SETTINGS. A connect alone is not enough: the
  // kernel completes it into the listen backlog even when gRPC has stopped
  // accepting (gRPC 1.51's accept loop ends for good at its first EMFILE).
  // With TLS the check is a TLS handshake (listener_probe.h).
  bool ListenerAccepts() const;
  // Every listener_check_interval_s until a drain starts: ListenerAccepts,
  // health NOT_SERVING after three failures in a row, SERVING again after a success.
  void CheckListenerLoop();

  const ServerOptions options_;
  JsonLogger* const logger_;
  ServerMetrics metrics_;
  WorkerPool pool_;
  std::unique_ptr<RefinerService> service_;
  std::unique_ptr<CompletionQueueServer> completion_queues_;  // when completion_queue_threads > 0
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  int port_ = 0;
  int health_port_ = 0;
  int metrics_port_ = 0;
  absl::Mutex drain_mutex_;
  std::optional<absl::Time> drain_start_ ABSL_GUARDED_BY(drain_mutex_);
  bool drained_ ABSL_GUARDED_BY(drain_mutex_) = false;
  absl::Mutex listener_check_mutex_;
  std::thread listener_check_ ABSL_GUARDED_BY(listener_check_mutex_);
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_REFINER_SERVER_H_
