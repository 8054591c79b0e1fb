// CompletionQueueServer: the Refiner service and grpc.health.v1 on gRPC's
// completion-queue API, polled by the server's own threads, one completion
// queue each.
//
// On the callback API every read and write completion of a stream is handed
// from the thread that polled the socket to one of gRPC's two callback
// threads before the reactor sees it, and the two take turns at polling (a
// futex and a context switch per wake-up, docs/benchmarks.md, "gRPC's
// floor"). Here the thread that takes a completion from its queue is the one
// that reacts to it: it moves the frame into the session's inbox, refines a
// cheap session's frame right there (SessionStream's inline rule) and starts
// the result's write, then goes back to its queue. Expensive sessions still
// go to the WorkerPool, as on the callback API. With one thread nothing
// crosses threads at all; a second polls the same sockets and brings some
// hand-offs back, but also a second core: on the 2-core machines of
// docs/benchmarks.md two carried the most sessions, so two is the default
// (ServerOptions::completion_queue_threads).
//
// No callback-API service may stay in the process, or gRPC starts its
// callback threads and they poll too: so DescribeSkeletons is answered here
// (RefinerService::Describe), and grpc.health.v1 too, from a HealthService
// (health_service.h) given to the builder in place of gRPC's built-in one,
// which runs on the callback API. Server reflection stays gRPC's (sync API:
// its thread waits on a queue of its own and polls no socket of ours).
//
// Admission, the stream's flow and how a session ends are RefinerService's
// (Admit, OpenStream, CloseStream), shared with the callback API, so the two
// differ only in who runs the reactions.
//
// A call's life: a request is posted on a queue (a stream's with its
// done-notification); when a client opens a call the request completes (a
// new one is posted in its place) and the call is answered: a unary one at
// once, a Refine stream admitted (a SessionStream over this call as its
// StreamTransport) or refused (Finish at once), a health Watch registered
// with the HealthService. A call is deleted once gRPC is done with it and no
// operation of it is outstanding; only then is its session closed (counted,
// logged, its slot freed).
//
//   CompletionQueueServer queues(&service, /*threads=*/1, &logger);
//   queues.AddTo(builder);                 // instead of builder.RegisterService(&service)
//   server = builder.BuildAndStart();
//   queues.Start();
//   server->GetHealthCheckService()->SetServingStatus(true);  // the HealthService
//   ...
//   server->Shutdown(deadline);            // ends the calls still open
//   queues.Stop();                         // waits for the calls, then the queues
#ifndef MOCAP_SERVER_COMPLETION_QUEUE_SERVER_H_
#define MOCAP_SERVER_COMPLETION_QUEUE_SERVER_H_

#include <memory>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/server_builder.h"
#include "mocap/refine/server/health.grpc.pb.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
#include "server/health_service.h"
#include "server/json_logger.h"
#include "server/refiner_service.h"

namespace mocap::server {

class CompletionQueueServer final {
 public:
  // Not copyable or movable: calls point at it.
  CompletionQueueServer(const CompletionQueueServer&) = delete;
  CompletionQueueServer& operator=(const CompletionQueueServer&) = delete;

  // service and logger must outlive this; threads >= 1.
  CompletionQueueServer(RefinerService* service, int threads, JsonLogger* logger);
  // Stop().
  ~CompletionQueueServer();

  // Registers the Refiner and health services, gives the builder the
  // HealthService in place of gRPC's and adds the queues. Before
  // builder.BuildAndStart().
  void AddTo(grpc::ServerBuilder& builder);
  // Posts the first requests and starts the polling threads. After
  // BuildAndStart succeeded.
  void Start();
  // After grpc::Server::Shutdown (which ends every call): waits until every
  // call is deleted, then shuts the queues down and joins the threads.
  // Idempotent.
  void Stop();

  int thread_count() const { return static_cast<int>(queues_.size()); }

 private:
  class Reactor;
  struct Tag;
  class RefineCall;
  template <class Request, class Response>
  class UnaryCall;
  class WatchCall;
  struct Methods;

  // Posts one request for a new call of each kind on queue `index`.
  void RequestCalls(int index);
  // Posts a new call (it requests itself from gRPC) and counts it.
  template <class CallType, class... Args>
  void Post(Args... args);
  // Deletes a call gRPC is done with and uncounts it.
  void Retire(Reactor* call);
  // The polling loop of queue `index`, until the queue is shut down and empty.
  void Poll(int index);

  RefinerService* const service_;
  JsonLogger* const logger_;
  const int thread_count_;
  v1::Refiner::AsyncService refiner_async_;
  ::grpc::health::v1::Health::AsyncService health_async_;
  HealthService* health_ = nullptr;   // owned by the grpc::Server (AddTo)
  std::unique_ptr<Methods> methods_;  // how the unary calls are requested and answered
  std::vector<std::unique_ptr<grpc::ServerCompletionQueue>> queues_;
  std::vector<std::thread> threads_;

  absl::Mutex mutex_;
  int live_calls_ ABSL_GUARDED_BY(mutex_) = 0;  // created, not yet deleted
  bool started_ ABSL_GUARDED_BY(mutex_) = false;
  bool stopped_ ABSL_GUARDED_BY(mutex_) = false;
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_COMPLETION_QUEUE_SERVER_H_
