#include "server/completion_queue_server.h"

#include <optional>
#include <string>
#include <utility>

#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "proto/wire/status_conversion.h"

namespace mocap::server {
namespace {

// Requests posted per queue for streams not yet opened. One would do (gRPC
// keeps unmatched calls until a request is posted); a few let a burst of
// opens be matched without waiting for the replacements.
constexpr int kRequestsPerQueue = 8;
// While Stop waits for calls, how often it logs that it still waits.
constexpr absl::Duration kStopReportInterval = absl::Seconds(5);

}  // namespace

// The service registered with gRPC: Refine as a completion-queue method,
// DescribeSkeletons answered by RefinerService on the callback API.
class CompletionQueueServer::Service final : public AsyncService {
 public:
  explicit Service(RefinerService* service) : service_(service) {}

  grpc::ServerUnaryReactor* DescribeSkeletons(grpc::CallbackServerContext* context,
                                              const v1::DescribeSkeletonsRequest* request,
                                              v1::DescribeSkeletonsResponse* response) override {
    return service_->DescribeSkeletons(context, request, response);
  }

 private:
  RefinerService* const service_;
};

// One Refine call, from its request to its deletion. It is the
// SessionStream's transport: the stream calls Start* and Finish with its own
// mutex held (one read and one write in flight at most, nothing after
// Finish); completions come back through OnEvent on the queue's thread,
// which never holds this call's mutex while it calls into the stream.
class CompletionQueueServer::Call final : public StreamTransport {
 public:
  enum class Op { kNew, kRead, kWrite, kFinish, kDone };

  // What a queue hands back: the call and which of its operations completed.
  struct Tag {
    Call* call;
    Op op;
  };

  Call(CompletionQueueServer* server, int queue_index)
      : server_(server),
        queue_index_(queue_index),
        queue_(server->queues_[queue_index].get()),
        new_tag_{this, Op::kNew},
        read_tag_{this, Op::kRead},
        write_tag_{this, Op::kWrite},
        finish_tag_{this, Op::kFinish},
        done_tag_{this, Op::kDone} {
    context_.AsyncNotifyWhenDone(&done_tag_);
    server->grpc_service_->RequestRefine(&context_, &stream_, queue_, queue_, &new_tag_);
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
    {
      absl::MutexLock lock(&mutex_);
      finish_started_ = true;
    }
    stream_.Finish(wire::ToGrpcStatus(status), &finish_tag_);
  }
  void Cancel() override { context_.TryCancel(); }

  // A completion of this call's operation `op`; may delete the call.
  void OnEvent(Op op, bool ok) {
    switch (op) {
      case Op::kNew:
        if (!ok) {  // the queue is shutting down: the request was never matched
          Delete();
          return;
        }
        server_->RequestCall(queue_index_);
        Open();
        break;
      case Op::kRead:
        session_->OnReadDone(ok);
        OperationCompleted();
        break;
      case Op::kWrite:
        session_->OnWriteDone(ok);
        OperationCompleted();
        break;
      case Op::kFinish: {
        absl::MutexLock lock(&mutex_);
        finish_done_ = true;
        break;
      }
      case Op::kDone: {
        // IsCancelled is valid once the done notification has come.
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
    MaybeDelete();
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

  // Deletes the call once gRPC is done with it, its Finish has completed and
  // no read or write is outstanding: nothing can reach it after that.
  void MaybeDelete() {
    {
      absl::MutexLock lock(&mutex_);
      if (!done_ || !finish_done_ || outstanding_ > 0) return;
    }
    Delete();
  }

  void Delete() {
    if (session_id_.has_value()) {
      bool cancelled = false;
      {
        absl::MutexLock lock(&mutex_);
        cancelled = cancelled_;
      }
      server_->service_->CloseStream(*session_id_, end_, cancelled);
    }
    CompletionQueueServer* server = server_;
    delete this;
    server->CallDeleted();
  }

  CompletionQueueServer* const server_;
  const int queue_index_;
  grpc::ServerCompletionQueue* const queue_;
  grpc::ServerContext context_;
  grpc::ServerAsyncReaderWriter<v1::RefineResponse, v1::RefineRequest> stream_{&context_};
  Tag new_tag_, read_tag_, write_tag_, finish_tag_, done_tag_;

  // Set by Open on the queue's thread before any other event of the call.
  std::optional<std::string> session_id_;
  std::shared_ptr<SessionStream> session_;
  RefinerService::StreamEnd end_;

  absl::Mutex mutex_;
  int outstanding_ ABSL_GUARDED_BY(mutex_) = 0;  // reads and writes started, not completed
  bool finish_started_ ABSL_GUARDED_BY(mutex_) = false;
  bool finish_done_ ABSL_GUARDED_BY(mutex_) = false;
  bool done_ ABSL_GUARDED_BY(mutex_) = false;
  bool cancelled_ ABSL_GUARDED_BY(mutex_) = false;
};

CompletionQueueServer::CompletionQueueServer(RefinerService* service, int threads,
                                             JsonLogger* logger)
    : service_(service),
      logger_(logger),
      thread_count_(threads),
      grpc_service_(std::make_unique<Service>(service)) {}

CompletionQueueServer::~CompletionQueueServer() { Stop(); }

void CompletionQueueServer::AddTo(grpc::ServerBuilder& builder) {
  builder.RegisterService(grpc_service_.get());
  for (int i = 0; i < thread_count_; ++i) queues_.push_back(builder.AddCompletionQueue());
}

void CompletionQueueServer::Start() {
  {
    absl::MutexLock lock(&mutex_);
    if (started_) return;
    started_ = true;
  }
  for (int i = 0; i < static_cast<int>(queues_.size()); ++i) {
    for (int r = 0; r < kRequestsPerQueue; ++r) RequestCall(i);
  }
  for (int i = 0; i < static_cast<int>(queues_.size()); ++i) {
    threads_.emplace_back([this, i] { Poll(i); });
  }
}

void CompletionQueueServer::RequestCall(int index) {
  {
    absl::MutexLock lock(&mutex_);
    ++live_calls_;
  }
  new Call(this, index);  // deletes itself
}

void CompletionQueueServer::CallDeleted() {
  absl::MutexLock lock(&mutex_);
  --live_calls_;
}

void CompletionQueueServer::Poll(int index) {
  grpc::ServerCompletionQueue* queue = queues_[index].get();
  void* tag = nullptr;
  bool ok = false;
  while (queue->Next(&tag, &ok)) {
    Call::Tag* event = static_cast<Call::Tag*>(tag);
    event->call->OnEvent(event->op, ok);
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
