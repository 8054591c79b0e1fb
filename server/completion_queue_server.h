// CompletionQueueServer: Refine on gRPC's completion-queue API, polled by the
// server's own threads, one completion queue each.
//
// On the callback API every read and write completion of a stream is handed
// from gRPC's poller to one of its callback threads before the reactor sees
// it (a futex and a context switch per frame, docs/benchmarks.md, "gRPC's
// floor"). Here the thread that takes a completion from its queue is the one
// that reacts to it: it moves the frame into the session's inbox, refines a
// cheap session's frame right there (SessionStream's inline rule) and starts
// the result's write, then goes back to its queue. Expensive sessions still
// go to the WorkerPool, as on the callback API.
//
// Admission, the stream's flow and how a session ends are RefinerService's
// (Admit, OpenStream, CloseStream), shared with the callback API, so the two
// differ only in who runs the reactions. DescribeSkeletons stays on the
// callback API.
//
// A call's life: a request is posted on a queue with its done-notification;
// when a client opens a stream the request completes (a new one is posted in
// its place), the call is admitted or refused (Finish at once), and an
// admitted call becomes a SessionStream over this call as its
// StreamTransport. The call is deleted once gRPC has reported it done, its
// Finish has completed and no read or write is outstanding; only then is the
// session closed (counted, logged, its slot freed).
//
//   CompletionQueueServer refine(&service, /*threads=*/2);
//   refine.AddTo(builder);                 // instead of builder.RegisterService(&service)
//   server = builder.BuildAndStart();
//   refine.Start();
//   ...
//   server->Shutdown(deadline);            // cancels the calls still open
//   refine.Stop();                         // waits for the calls, then the queues
#ifndef MOCAP_SERVER_COMPLETION_QUEUE_SERVER_H_
#define MOCAP_SERVER_COMPLETION_QUEUE_SERVER_H_

#include <memory>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/server_builder.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"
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

  // Registers Refine (completion queue) and DescribeSkeletons (callback API,
  // answered by service) and adds the queues. Before builder.BuildAndStart().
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
  class Call;
  using AsyncService = v1::Refiner::WithCallbackMethod_DescribeSkeletons<
      v1::Refiner::WithAsyncMethod_Refine<v1::Refiner::Service>>;
  class Service;

  // Posts one request for a new Refine call on queue `index`.
  void RequestCall(int index);
  // The polling loop of queue `index`, until the queue is shut down and empty.
  void Poll(int index);
  // A call was deleted.
  void CallDeleted();

  RefinerService* const service_;
  JsonLogger* const logger_;
  const int thread_count_;
  std::unique_ptr<Service> grpc_service_;
  std::vector<std::unique_ptr<grpc::ServerCompletionQueue>> queues_;
  std::vector<std::thread> threads_;

  absl::Mutex mutex_;
  int live_calls_ ABSL_GUARDED_BY(mutex_) = 0;  // created, not yet deleted
  bool started_ ABSL_GUARDED_BY(mutex_) = false;
  bool stopped_ ABSL_GUARDED_BY(mutex_) = false;
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_COMPLETION_QUEUE_SERVER_H_
