// RefinerService: the gRPC service mocap.refine.v1.Refiner, and the rules of
// its streams whichever gRPC API carries them.
//
// Registered as it is, it serves Refine on gRPC's callback API: one reactor
// per stream. The completion-queue server (completion_queue_server.h) serves
// Refine on its own polling threads instead and uses the same admission,
// stream and end rules (Admit, OpenStream, CloseStream). Admission, in this order:
//   tokens configured and the call has none or a wrong one -> UNAUTHENTICATED
//   TLS configured and the call came in on the plaintext health port -> UNAUTHENTICATED
//   draining                                  -> UNAVAILABLE
//   --max_sessions sessions already open      -> RESOURCE_EXHAUSTED
// and at SessionOpen, a session whose charge (session_memory_budget.h) would
// exceed --session_memory_budget_bytes -> RESOURCE_EXHAUSTED.
// An admitted stream becomes a SessionStream; the reactor forwards reactions
// to it. The open streams, the session limit and the drain are a SessionTable
// (session_table.h). A thread checks every open stream's open and idle
// timeouts four times a second. A session is logged and counted once gRPC is done with
// it (OnDone), with its real outcome: OK only if the client got the status. A cheap session (no DE)
// is refined in the reaction that read its frame, an expensive one on the worker pool (the rule:
// session_stream.h). DescribeSkeletons answers from the built-in tables (same admission checks
// except the session limit).
//
//   RefinerService service(options, &pool, &metrics, &logger);
//   builder.RegisterService(&service);
//   ...
//   service.StartDrain();                       // final checkpoints, then UNAVAILABLE
//   service.WaitForSessions(absl::Now() + absl::Seconds(10));
#ifndef MOCAP_SERVER_REFINER_SERVICE_H_
#define MOCAP_SERVER_REFINER_SERVICE_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "proto/wire/frame_conversion.h"
#include "proto/wire/session_config.h"
#include "server/frame_rate_bound.h"
#include "server/json_logger.h"
#include "server/server_metrics.h"
#include "server/session.h"
#include "server/session_memory_budget.h"
#include "server/session_stream.h"
#include "server/session_table.h"
#include "server/token_authenticator.h"
#include "server/worker_pool.h"

namespace mocap::server {

struct ServiceOptions {
  int max_sessions = 256;               // open sessions; one more -> RESOURCE_EXHAUSTED
  int inbox_capacity = 64;              // frames per session read and not yet refined
  int outbox_capacity = 64;             // responses per session produced and not yet written
  int64_t inbox_bytes = 256 << 10;      // their serialised bytes, per session
  int64_t outbox_bytes = 1 << 20;       // likewise for the outbox
  int64_t max_message_bytes = 1 << 20;  // a larger response ends its session
  // Session::Options: checkpoint bytes per frame above this -> refused at open.
  int64_t max_checkpoint_bytes_per_frame = 16 << 10;
  // Session::Options::max_checkpoint_bytes: a set-up whose worst-case
  // checkpoint is larger is refused at open (capped at max_message_bytes).
  int64_t max_checkpoint_bytes = 512 << 10;
  std::string checkpoint_key;  // Session::Options::checkpoint_key; empty = unauthenticated
  // SessionStream::Options: no message within open_timeout, nothing read or
  // written for idle_timeout -> DEADLINE_EXCEEDED. InfiniteDuration = never.
  absl::Duration open_timeout = absl::InfiniteDuration();
  absl::Duration idle_timeout = absl::InfiniteDuration();
  bool run_cheap_inline = true;              // SessionStream::Options::run_cheap_inline
  wire::OpenDefaults defaults;               // method for METHOD_UNSPECIFIED, checkpoint interval
  wire::FrameLimits limits;                  // absurd-coordinate bound
  std::optional<TokenAuthenticator> tokens;  // nullopt: no bearer tokens required
  bool require_tls = false;                  // refuse calls that did not come over TLS
  // SessionStream::Options::frame_rate: frames beyond factor · nominal rate
  // (after a burst) are served after the sessions within theirs; factor 0 = none.
  FrameRateBound::Options frame_rate;
  // SessionMemoryBudget of all open sessions, bytes; 0 = none.
  int64_t session_memory_budget_bytes = 0;
  int64_t http2_stream_window_bytes = 64 << 10;  // for each session's charge
};

class RefinerService final : public ::mocap::refine::v1::Refiner::CallbackService {
 public:
  // Not copyable or movable: reactors point at it.
  RefinerService(const RefinerService&) = delete;
  RefinerService& operator=(const RefinerService&) = delete;

  // pool, metrics and logger must outlive the service.
  RefinerService(ServiceOptions options, WorkerPool* pool, ServerMetrics* metrics,
                 JsonLogger* logger);
  ~RefinerService() override;

  // How a stream ended: what Finish was given and the session's counters
  // (SessionStreamHooks::on_finish); thread-safe.
  class StreamEnd {
   public:
    void Set(const absl::Status& status, const v1::SessionSummary& summary);
    // The status, or CANCELLED when Finish was never reached.
    std::pair<absl::Status, v1::SessionSummary> Get() const;

   private:
    mutable absl::Mutex mutex_;
    std::optional<absl::Status> status_ ABSL_GUARDED_BY(mutex_);
    v1::SessionSummary summary_ ABSL_GUARDED_BY(mutex_);
  };

  // Admits a Refine call: its session id and slot, or the refusal (counted
  // and logged here). Every admitted id must reach CloseStream.
  absl::StatusOr<std::string> Admit(const grpc::ServerContextBase& context);
  // The SessionStream of an admitted call over `transport`, attached to the
  // session table and started; its end is recorded in *end. transport and
  // end must outlive every call into the stream.
  std::shared_ptr<SessionStream> OpenStream(const std::string& session_id, const std::string& peer,
                                            StreamTransport* transport, StreamEnd* end);
  // gRPC is done with an admitted call: counts and logs how it really ended
  // (a stream finished OK whose client cancelled, `cancelled`, ended
  // CANCELLED) and frees its slot.
  void CloseStream(const std::string& session_id, const StreamEnd& end, bool cancelled);

  // DescribeSkeletons' answer (same admission checks except the session
  // limit), for either API.
  grpc::Status Describe(const grpc::ServerContextBase& context,
                        const v1::DescribeSkeletonsRequest& request,
                        v1::DescribeSkeletonsResponse* response);

  grpc::ServerBidiReactor<v1::RefineRequest, v1::RefineResponse>* Refine(
      grpc::CallbackServerContext* context) override;
  grpc::ServerUnaryReactor* DescribeSkeletons(grpc::CallbackServerContext* context,
                                              const v1::DescribeSkeletonsRequest* request,
                                              v1::DescribeSkeletonsResponse* response) override;

  // Refuses new streams from now on and asks every open one to drain.
  void StartDrain();
  // True once every admitted stream is done (false if the deadline passed first).
  bool WaitForSessions(absl::Time deadline);
  int active_sessions() const;

 private:
  class SessionReactor;
  class RejectReactor;

  // OK, or the status to refuse the call with (and the metric reason).
  absl::Status Authorize(const grpc::ServerContextBase& context, Rejection* reason) const;
  // Checks every open stream's timeouts every kReapInterval until destruction.
  void ReapLoop();

  const ServiceOptions options_;
  WorkerPool* const pool_;
  ServerMetrics* const metrics_;
  JsonLogger* const logger_;
  // Admission, drain and the open streams; ids start with a random prefix
  // per process, so they differ across replicas.
  SessionTable sessions_;
  // Sessions reserve from it at open; null when the budget is 0 (none).
  std::unique_ptr<SessionMemoryBudget> memory_budget_;

  absl::Mutex reaper_mutex_;
  bool stop_reaper_ ABSL_GUARDED_BY(reaper_mutex_) = false;
  std::thread reaper_;  // runs ReapLoop when a timeout is set
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_REFINER_SERVICE_H_
