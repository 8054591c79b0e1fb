#include "server/refiner_service.h"

#include <algorithm>
#include <random>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/skeleton/builtin.h"
#include "proto/wire/status_conversion.h"

namespace mocap::server {
namespace {

// How often open and idle timeouts are checked (they are seconds and up).
constexpr absl::Duration kReapInterval = absl::Milliseconds(250);

std::string RandomIdPrefix() {
  std::random_device device;
  return absl::StrFormat("%08x", static_cast<uint32_t>(device()));
}

}  // namespace

// Refuses a stream: finishes at once, deletes itself when gRPC is done.
class RefinerService::RejectReactor final
    : public grpc::ServerBidiReactor<v1::RefineRequest, v1::RefineResponse> {
 public:
  explicit RejectReactor(const absl::Status& status) { Finish(wire::ToGrpcStatus(status)); }
  void OnDone() override { delete this; }
};

// One admitted stream on the callback API: forwards reactions to its
// SessionStream.
class RefinerService::SessionReactor final
    : public grpc::ServerBidiReactor<v1::RefineRequest, v1::RefineResponse> {
 public:
  SessionReactor(RefinerService* service, grpc::CallbackServerContext* context,
                 std::string session_id)
      : service_(service), context_(context), session_id_(std::move(session_id)), transport_(this) {
    stream_ = service->OpenStream(session_id_, context->peer(), &transport_, &end_);
  }

  void OnReadDone(bool ok) override { stream_->OnReadDone(ok); }
  void OnWriteDone(bool ok) override { stream_->OnWriteDone(ok); }
  void OnCancel() override { stream_->OnCancel(); }
  // IsCancelled is valid in OnDone for the callback API.
  void OnDone() override {
    service_->CloseStream(session_id_, end_, context_->IsCancelled());
    delete this;
  }

 private:
  class Transport final : public StreamTransport {
   public:
    explicit Transport(SessionReactor* reactor) : reactor_(reactor) {}
    void StartRead(v1::RefineRequest* request) override { reactor_->StartRead(request); }
    void StartWrite(const v1::RefineResponse* response) override { reactor_->StartWrite(response); }
    void Finish(const absl::Status& status) override {
      reactor_->Finish(wire::ToGrpcStatus(status));
    }
    void Cancel() override { reactor_->context_->TryCancel(); }

   private:
    SessionReactor* const reactor_;
  };

  RefinerService* const service_;
  grpc::CallbackServerContext* const context_;  // gRPC's, valid until OnDone
  const std::string session_id_;
  Transport transport_;
  StreamEnd end_;
  std::shared_ptr<SessionStream> stream_;
};

void RefinerService::StreamEnd::Set(const absl::Status& status, const v1::SessionSummary& summary) {
  absl::MutexLock lock(&mutex_);
  status_ = status;
  summary_ = summary;
}

std::pair<absl::Status, v1::SessionSummary> RefinerService::StreamEnd::Get() const {
  absl::MutexLock lock(&mutex_);
  return {status_.value_or(absl::CancelledError("the stream ended before it finished")), summary_};
}

RefinerService::RefinerService(ServiceOptions options, WorkerPool* pool, ServerMetrics* metrics,
                               JsonLogger* logger)
    : options_(std::move(options)),
      pool_(pool),
      metrics_(metrics),
      logger_(logger),
      sessions_(options_.max_sessions, RandomIdPrefix()) {
  if (options_.session_memory_budget_bytes > 0) {
    memory_budget_ = std::make_unique<SessionMemoryBudget>(
        options_.session_memory_budget_bytes,
        [metrics](int64_t reserved) { metrics->SessionMemoryReserved(reserved); });
  }
  if (options_.open_timeout != absl::InfiniteDuration() ||
      options_.idle_timeout != absl::InfiniteDuration()) {
    reaper_ = std::thread([this] { ReapLoop(); });
  }
}

RefinerService::~RefinerService() {
  {
    absl::MutexLock lock(&reaper_mutex_);
    stop_reaper_ = true;
  }
  if (reaper_.joinable()) reaper_.join();
}

void RefinerService::ReapLoop() {
  for (;;) {
    {
      absl::MutexLock lock(&reaper_mutex_);
      auto stopping = [this]()
                          ABSL_EXCLUSIVE_LOCKS_REQUIRED(reaper_mutex_) { return stop_reaper_; };
      if (reaper_mutex_.AwaitWithTimeout(absl::Condition(&stopping), kReapInterval)) return;
    }
    const std::vector<std::shared_ptr<SessionStream>> streams = sessions_.Streams();
    const absl::Time now = absl::Now();
    for (const std::shared_ptr<SessionStream>& stream : streams) {
      stream->CheckTimeouts(now);
    }
  }
}

absl::Status RefinerService::Authorize(const grpc::ServerContextBase& context,
                                       Rejection* reason) const {
  *reason = Rejection::kUnauthenticated;
  if (options_.tokens.has_value()) {
    std::optional<absl::string_view> header;
    const auto& metadata = context.client_metadata();
    auto found = metadata.find("authorization");
    if (found != metadata.end())
      header = absl::string_view(found->second.data(), found->second.size());
    if (absl::Status checked = options_.tokens->Check(header); !checked.ok()) return checked;
  }
  if (options_.require_tls) {
    const std::vector<grpc::string_ref> security =
        context.auth_context()->FindPropertyValues("transport_security_type");
    if (security.empty() || security.front() != "ssl") {
      return absl::UnauthenticatedError("this server takes calls over TLS only");
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> RefinerService::Admit(const grpc::ServerContextBase& context) {
  Rejection reason = Rejection::kUnauthenticated;
  absl::Status admitted = Authorize(context, &reason);
  if (admitted.ok()) {
    absl::StatusOr<std::string> reserved = sessions_.Reserve();
    if (reserved.ok()) {
      metrics_->SessionStarted();
      return reserved;
    }
    reason =
        absl::IsUnavailable(reserved.status()) ? Rejection::kDraining : Rejection::kMaxSessions;
    admitted = reserved.status();
  }
  metrics_->Rejected(reason);
  logger_->Warning("stream_rejected", "",
                   {{"peer", context.peer()},
                    {"status", absl::StatusCodeToString(admitted.code())},
                    {"message", std::string(admitted.message())}});
  return admitted;
}

std::shared_ptr<SessionStream> RefinerService::OpenStream(const std::string& session_id,
                                                          const std::string& peer,
                                                          StreamTransport* transport,
                                                          StreamEnd* end) {
  Session::Options session_options;
  session_options.session_id = session_id;
  session_options.defaults = options_.defaults;
  session_options.limits = options_.limits;
  session_options.inbox_capacity = static_cast<uint32_t>(options_.inbox_capacity);
  session_options.max_checkpoint_bytes =
      std::min(options_.max_checkpoint_bytes, options_.max_message_bytes);
  session_options.max_checkpoint_bytes_per_frame = options_.max_checkpoint_bytes_per_frame;
  session_options.checkpoint_key = options_.checkpoint_key;
  session_options.memory_budget = memory_budget_.get();
  session_options.inbox_bytes = options_.inbox_bytes;
  session_options.outbox_bytes = options_.outbox_bytes;
  session_options.http2_stream_window_bytes = options_.http2_stream_window_bytes;
  SessionStream::Options options;
  options.session_id = session_id;
  options.inbox_capacity = options_.inbox_capacity;
  options.outbox_capacity = options_.outbox_capacity;
  options.run_cheap_inline = options_.run_cheap_inline;
  options.inbox_bytes = options_.inbox_bytes;
  options.outbox_bytes = options_.outbox_bytes;
  options.max_message_bytes = options_.max_message_bytes;
  options.open_timeout = options_.open_timeout;
  options.idle_timeout = options_.idle_timeout;
  options.frame_rate = options_.frame_rate;

  SessionStreamHooks hooks;
  ServerMetrics* metrics = metrics_;
  JsonLogger* logger = logger_;
  hooks.on_opened = [logger, session_id, peer](const v1::SessionOpened& opened) {
    logger->Info("session_opened", session_id,
                 {{"peer", peer},
                  {"skeleton", opened.skeleton().name()},
                  {"method", opened.method_name()},
                  {"lag_ms", opened.lag_ms()},
                  {"checkpoint_interval_frames", opened.checkpoint_interval_frames()}});
  };
  hooks.on_frame = [metrics](FrameOutcome outcome, absl::Duration processing) {
    metrics->FrameHandled(outcome, processing);
  };
  hooks.on_result_written = [metrics](absl::Duration end_to_end) {
    metrics->ResultWritten(end_to_end);
  };
  hooks.on_inbox_change = [metrics](int delta) { metrics->InboxChanged(delta); };
  hooks.on_over_rate_frame = [metrics] { metrics->FrameOverRate(); };
  hooks.on_finish = [end](const absl::Status& status, const v1::SessionSummary& summary) {
    end->Set(status, summary);
  };
  auto stream = std::make_shared<SessionStream>(
      std::move(options), std::make_unique<Session>(std::move(session_options)), transport, pool_,
      std::move(hooks));
  sessions_.Attach(session_id, stream);
  stream->Start();
  return stream;
}

void RefinerService::CloseStream(const std::string& session_id, const StreamEnd& end,
                                 bool cancelled) {
  auto [status, summary] = end.Get();
  if (status.ok() && cancelled) {
    status = absl::CancelledError(
        "the client cancelled or the connection broke before the stream's status was delivered");
  }
  metrics_->SessionFinished(status);
  const std::string code = absl::StatusCodeToString(status.code());
  const std::string message(status.message());
  if (status.ok() || absl::IsUnavailable(status) || absl::IsCancelled(status)) {
    logger_->Info("session_finished", session_id,
                  {{"status", code},
                   {"message", message},
                   {"frames_received", summary.frames_received()},
                   {"frames_refined", summary.frames_refined()},
                   {"duplicates_ignored", summary.duplicates_ignored()},
                   {"missing_joint_frames", summary.missing_joint_frames()}});
  } else {
    logger_->Warning("session_failed", session_id,
                     {{"status", code},
                      {"message", message},
                      {"frames_received", summary.frames_received()},
                      {"frames_refined", summary.frames_refined()}});
  }
  sessions_.Remove(session_id);
}

grpc::ServerBidiReactor<v1::RefineRequest, v1::RefineResponse>* RefinerService::Refine(
    grpc::CallbackServerContext* context) {
  absl::StatusOr<std::string> session_id = Admit(*context);
  if (!session_id.ok()) return new RejectReactor(session_id.status());
  return new SessionReactor(this, context, *std::move(session_id));
}

grpc::Status RefinerService::Describe(const grpc::ServerContextBase& context,
                                      const v1::DescribeSkeletonsRequest& request,
                                      v1::DescribeSkeletonsResponse* response) {
  Rejection reason = Rejection::kUnauthenticated;
  if (absl::Status authorized = Authorize(context, &reason); !authorized.ok()) {
    metrics_->Rejected(reason);
    return wire::ToGrpcStatus(authorized);
  }
  std::vector<std::string> names = skeleton::BuiltInNames();
  if (!request.name().empty()) names = {request.name()};
  for (const std::string& name : names) {
    absl::StatusOr<skeleton::Skeleton> skeleton = skeleton::BuiltIn(name);
    if (!skeleton.ok()) return wire::ToGrpcStatus(skeleton.status());
    *response->add_skeletons() = wire::DescribeSkeleton(*skeleton);
  }
  for (const std::string& method : pipeline::MethodNames()) response->add_method_names(method);
  response->set_default_method(wire::MethodToProto(options_.defaults.method.method));
  return grpc::Status::OK;
}

grpc::ServerUnaryReactor* RefinerService::DescribeSkeletons(
    grpc::CallbackServerContext* context, const v1::DescribeSkeletonsRequest* request,
    v1::DescribeSkeletonsResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(Describe(*context, *request, response));
  return reactor;
}

void RefinerService::StartDrain() {
  const int drained = sessions_.StartDrain();
  logger_->Info("drain_started", "", {{"open_sessions", static_cast<int64_t>(drained)}});
}

bool RefinerService::WaitForSessions(absl::Time deadline) {
  return sessions_.WaitUntilEmpty(deadline);
}

int RefinerService::active_sessions() const { return sessions_.size(); }

}  // namespace mocap::server
