#include "server/completion_queue_server.h"

#include <functional>
#include <optional>
#include <string>
#include <utility>

#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "grpcpp/ext/health_check_service_server_builder_option.h"
#include "proto/wire/status_conversion.h"

namespace mocap::server {
namespace {

namespace health = ::grpc::health::v1;

// Refine requests posted per queue for streams not yet opened. One would do
// (gRPC keeps unmatched calls until a request is posted); a few let a burst
// of opens be matched without waiting for the replacements. The rare unary
// calls and watches get one each.
constexpr int kRefineRequestsPerQueue = 8;
// While Stop waits for calls, how often it logs that it still waits.
constexpr absl::Duration kStopReportInterval = absl::Seconds(5);

}  // namespace

// Whatever a queue's tag points at: a call, told which of its operations
// completed.
class CompletionQueueServer::Reactor {
 public:
  virtual ~Reactor() = default;
  // May delete the call.
  virtual void OnEvent(int op, bool ok) = 0;
};

struct CompletionQueueServer::Tag {
  Reactor* reactor;
  int op;
};

template <class CallType, class... Args>
void CompletionQueueServer::Post(Args... args) {
  {
    absl::MutexLock lock(&mutex_);
    ++live_calls_;
  }
  new CallType(this, args...);  // deleted by Retire
}

void CompletionQueueServer::Retire(Reactor* call) {
  delete call;
  absl::MutexLock lock(&mutex_);
  --live_calls_;
}

// How a unary method is requested from gRPC and answered.
template <class Request, class Response>
struct UnaryMethod {
  std::function<void(grpc::ServerContext*, Request*, grpc::ServerAsyncResponseWriter<Response>*,
                     grpc::ServerCompletionQueue*, void*)>
      request;
  std::function<grpc::Status(const grpc::ServerContext&, const Request&, Response*)> answer;
};

struct CompletionQueueServer::Methods {
  UnaryMethod<v1::DescribeSkeletonsRequest, v1::DescribeSkeletonsResponse> describe;
  UnaryMethod<health::HealthCheckRequest, health::HealthCheckResponse> check;
};

// One unary call: answered on the queue's thread when it arrives, deleted
// when its Finish completes.
template <class Request, class Response>
class CompletionQueueServer::UnaryCall final : public Reactor {
 public:
  enum Op { kNew, kFinish };

  UnaryCall(CompletionQueueServer* server, int queue_index,
            const UnaryMethod<Request, Response>* method)
      : server_(server), queue_index_(queue_index), method_(method) {
    grpc::ServerCompletionQueue* queue = server->queues_[queue_index].get();
    method->request(&context_, &request_, &writer_, queue, &new_tag_);
  }

  void OnEvent(int op, bool ok) override {
    if (op == kNew && ok) {
      server_->Post<UnaryCall>(queue_index_, method_);  // the next request
      Response response;
      const grpc::Status status = method_->answer(context_, request_, &response);
      if (status.ok()) {
        writer_.Finish(response, status, &finish_tag_);
      } else {
        writer_.FinishWithError(status, &finish_tag_);
      }
      return;
    }
    // kFinish, or a request never matched (the queue is shutting down).
    server_->Retire(this);
  }

 private:
  CompletionQueueServer* const server_;
  const int queue_index_;
  const UnaryMethod<Request, Response>* const method_;
  grpc::ServerContext context_;
  Request request_;
  grpc::ServerAsyncResponseWriter<Response> writer_{&context_};
  Tag new_tag_{this, kNew};
  Tag finish_tag_{this, kFinish};
};

// One grpc.health.v1.Health/Watch stream: the name's status at once, then
// each change, until the client goes away or the server shuts down. The
// HealthService calls OnStatus from whichever thread changes a status.
class CompletionQueueServer::WatchCall final : public Reactor {
 public:
  enum Op { kNew, kWrite, kDone };

  WatchCall(CompletionQueueServer* server, int queue_index)
      : server_(server), queue_index_(queue_index) {
    grpc::ServerCompletionQueue* queue = server->queues_[queue_index].get();
    context_.AsyncNotifyWhenDone(&done_tag_);
    server->health_async_.RequestWatch(&context_, &request_, &writer_, queue, queue, &new_tag_);
  }

  void OnEvent(int op, bool ok) override {
    switch (op) {
      case kNew:
        if (!ok) {  // never matched: no done-notification will come
          server_->Retire(this);
          return;
        }
        server_->Post<WatchCall>(queue_index_);
        watch_id_ = server_->health_->Watch(request_.service(),
                                            [this](HealthStatus status) { OnStatus(status); });
        break;
      case kWrite: {
        absl::MutexLock lock(&mutex_);
        writing_ = false;
        if (ok && pending_ && !done_) WriteLocked();
        break;
      }
      case kDone: {
        if (watch_id_.has_value()) server_->health_->Unwatch(*watch_id_);
        absl::MutexLock lock(&mutex_);
        done_ = true;
        break;
      }
    }
    {
      absl::MutexLock lock(&mutex_);
      if (!done_ || writing_) return;
    }
    server_->Retire(this);
  }

 private:
  void OnStatus(HealthStatus status) {
    absl::MutexLock lock(&mutex_);
    latest_ = status;
    pending_ = true;
    if (!writing_ && !done_) WriteLocked();
  }

  void WriteLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
    pending_ = false;
    writing_ = true;
    response_.set_status(latest_);
    writer_.Write(response_, &write_tag_);
  }

  CompletionQueueServer* const server_;
  const int queue_index_;
  grpc::ServerContext context_;
  health::HealthCheckRequest request_;
  grpc::ServerAsyncWriter<health::HealthCheckResponse> writer_{&context_};
  Tag new_tag_{this, kNew};
  Tag write_tag_{this, kWrite};
  Tag done_tag_{this, kDone};
  std::optional<int64_t> watch_id_;  // set and read on the queue's thread

  absl::Mutex mutex_;
  health::HealthCheckResponse response_ ABSL_GUARDED_BY(mutex_);  // the one in flight
  HealthStatus latest_ ABSL_GUARDED_BY(mutex_) = health::HealthCheckResponse::UNKNOWN;
  bool pending_ ABSL_GUARDED_BY(mutex_) = false;  // latest_ not written yet
  bool writing_ ABSL_GUARDED_BY(mutex_) = false;
  bool done_ ABSL_GUARDED_BY(mutex_) = false;
};

// One Refine call, from its request to its deletion. It is the
// SessionStream's transport: the stream calls Start* and Finish with its own
// mutex held (one read and one write in flight at most, nothing after
// Finish); completions come back through OnEvent on the queue's thread,
// which never holds this call's mutex while it calls into the stream.
class CompletionQueueServer::RefineCall final : public Reactor, public StreamTransport {
 public:
  enum Op { kNew, kRead, kWrite, kFinish, kDone };

  RefineCall(CompletionQueueServer* server, int queue_index)
      : server_(server), queue_index_(queue_index) {
    grpc::ServerCompletionQueue* queue = server->queues_[queue_index].get();
    context_.AsyncNotifyWhenDone(&done_tag_);
    server->refiner_async_.RequestRefine(&context_, &stream_, queue, queue, &new_tag_);
  }

  void StartRead(v1::RefineRequest* request) override {
    {
      absl::MutexLock lock(&mutex_);
      ++outstanding_;
    }
    stream_.Read(request, &read_tag_);
  }
  void StartWrite(const v1::RefineResponse* response) override {
    {
      absl::MutexLock lock(&mutex_);
      ++outstanding_;
    }
    stream_.Write(*response, &write_tag_);
  }
  void Finish(const absl::Status& status) override {
    stream_.Finish(wire::ToGrpcStatus(status), &finish_tag_);
  }
  void Cancel() override { context_.TryCancel(); }

  void OnEvent(int op, bool ok) override {
    switch (op) {
      case kNew:
        if (!ok) {  // never matched: no done-notification will come
          Retire();
          return;
        }
        server_->Post<RefineCall>(queue_index_);
        Open();
        break;
      case kRead:
        session_->OnReadDone(ok);
        OperationCompleted();
        break;
      case kWrite:
        session_->OnWriteDone(ok);
        OperationCompleted();
        break;
      case kFinish: {
        absl::MutexLock lock(&mutex_);
        finish_done_ = true;
        break;
      }
      case kDone: {
        // IsCancelled is valid once the done-notification has come.
        const bool cancelled = context_.IsCancelled();
        {
          absl::MutexLock lock(&mutex_);
          done_ = true;
          cancelled_ = cancelled;
        }
        if (cancelled && session_ != nullptr) session_->OnCancel();
        break;
      }
    }
    // Gone from gRPC, Finish completed and no read or write outstanding:
    // nothing can reach the call after that.
    {
      absl::MutexLock lock(&mutex_);
      if (!done_ || !finish_done_ || outstanding_ > 0) return;
    }
    Retire();
  }

 private:
  // The request matched a client's stream: admit it or refuse it.
  void Open() {
    absl::StatusOr<std::string> session_id = server_->service_->Admit(context_);
    if (!session_id.ok()) {
      Finish(session_id.status());
      return;
    }
    session_id_ = *std::move(session_id);
    session_ = server_->service_->OpenStream(*session_id_, context_.peer(), this, &end_);
  }

  // A read or a write completed.
  void OperationCompleted() {
    absl::MutexLock lock(&mutex_);
    --outstanding_;
  }

  // Closes the session, if one was admitted, and deletes the call.
  void Retire() {
    if (session_id_.has_value()) {
      bool cancelled = false;
      {
        absl::MutexLock lock(&mutex_);
        cancelled = cancelled_;
      }
      server_->service_->CloseStream(*session_id_, end_, cancelled);
    }
    server_->Retire(this);
  }

  CompletionQueueServer* const server_;
  const int queue_index_;
  grpc::ServerContext context_;
  grpc::ServerAsyncReaderWriter<v1::RefineResponse, v1::RefineRequest> stream_{&context_};
  Tag new_tag_{this, kNew};
  Tag read_tag_{this, kRead};
  Tag write_tag_{this, kWrite};
  Tag finish_tag_{this, kFinish};
  Tag done_tag_{this, kDone};

  // Set by Open on the queue's thread before any other event of the call.
  std::optional<std::string> session_id_;
  std::shared_ptr<SessionStream> session_;
  RefinerService::StreamEnd end_;

  absl::Mutex mutex_;
  int outstanding_ ABSL_GUARDED_BY(mutex_) = 0;  // reads and writes started, not completed
  bool finish_done_ ABSL_GUARDED_BY(mutex_) = false;
  bool done_ ABSL_GUARDED_BY(mutex_) = false;
  bool cancelled_ ABSL_GUARDED_BY(mutex_) = false;
};

CompletionQueueServer::CompletionQueueServer(RefinerService* service, int threads,
                                             JsonLogger* logger)
    : service_(service),
      logger_(logger),
      thread_count_(threads),
      methods_(std::make_unique<Methods>()) {
  methods_->describe.request =
      [this](grpc::ServerContext* context, v1::DescribeSkeletonsRequest* request,
             grpc::ServerAsyncResponseWriter<v1::DescribeSkeletonsResponse>* writer,
             grpc::ServerCompletionQueue* queue, void* tag) {
        refiner_async_.RequestDescribeSkeletons(context, request, writer, queue, queue, tag);
      };
  methods_->describe.answer = [this](const grpc::ServerContext& context,
                                     const v1::DescribeSkeletonsRequest& request,
                                     v1::DescribeSkeletonsResponse* response) {
    return service_->Describe(context, request, response);
  };
  methods_->check.request =
      [this](grpc::ServerContext* context, health::HealthCheckRequest* request,
             grpc::ServerAsyncResponseWriter<health::HealthCheckResponse>* writer,
             grpc::ServerCompletionQueue* queue, void* tag) {
        health_async_.RequestCheck(context, request, writer, queue, queue, tag);
      };
  methods_->check.answer = [this](const grpc::ServerContext&,
                                  const health::HealthCheckRequest& request,
                                  health::HealthCheckResponse* response) {
    const std::optional<HealthStatus> status = health_->Status(request.service());
    if (!status.has_value()) return grpc::Status(grpc::StatusCode::NOT_FOUND, "unknown service");
    response->set_status(*status);
    return grpc::Status::OK;
  };
}

CompletionQueueServer::~CompletionQueueServer() { Stop(); }

void CompletionQueueServer::AddTo(grpc::ServerBuilder& builder) {
  auto health = std::make_unique<HealthService>();
  health_ = health.get();
  builder.SetOption(
      std::make_unique<grpc::HealthCheckServiceServerBuilderOption>(std::move(health)));
  builder.RegisterService(&refiner_async_);
  builder.RegisterService(&health_async_);
  for (int i = 0; i < thread_count_; ++i) queues_.push_back(builder.AddCompletionQueue());
}

void CompletionQueueServer::Start() {
  {
    absl::MutexLock lock(&mutex_);
    if (started_) return;
    started_ = true;
  }
  for (int i = 0; i < static_cast<int>(queues_.size()); ++i) RequestCalls(i);
  for (int i = 0; i < static_cast<int>(queues_.size()); ++i) {
    threads_.emplace_back([this, i] { Poll(i); });
  }
}

void CompletionQueueServer::RequestCalls(int index) {
  for (int r = 0; r < kRefineRequestsPerQueue; ++r) Post<RefineCall>(index);
  Post<WatchCall>(index);
  Post<UnaryCall<v1::DescribeSkeletonsRequest, v1::DescribeSkeletonsResponse>>(index,
                                                                               &methods_->describe);
  Post<UnaryCall<health::HealthCheckRequest, health::HealthCheckResponse>>(index, &methods_->check);
}

void CompletionQueueServer::Poll(int index) {
  grpc::ServerCompletionQueue* queue = queues_[index].get();
  void* tag = nullptr;
  bool ok = false;
  while (queue->Next(&tag, &ok)) {
    const Tag* event = static_cast<const Tag*>(tag);
    event->reactor->OnEvent(event->op, ok);
  }
}

void CompletionQueueServer::Stop() {
  {
    absl::MutexLock lock(&mutex_);
    if (stopped_) return;
    stopped_ = true;
    if (!started_) {
      void* tag = nullptr;
      bool ok = false;
      for (auto& queue : queues_) {
        queue->Shutdown();
        while (queue->Next(&tag, &ok)) {
        }
      }
      return;
    }
    // grpc::Server::Shutdown fails the requests never matched and ends
    // every open call; each comes back through its queue and is deleted. A
    // call still open may start an operation (a worker finishing a frame),
    // which must not meet a queue that is shut down.
    auto all_deleted = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) { return live_calls_ == 0; };
    while (!mutex_.AwaitWithTimeout(absl::Condition(&all_deleted), kStopReportInterval)) {
      logger_->Warning("calls_still_open", "",
                       {{"calls", static_cast<int64_t>(live_calls_)},
                        {"message", "waiting for open calls to end before the queues stop"}});
    }
  }
  for (auto& queue : queues_) queue->Shutdown();
  for (std::thread& thread : threads_) thread.join();
  threads_.clear();
}

}  // namespace mocap::server
