#include "client/lib/callback_session.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "proto/wire/frame_conversion.h"
#include "proto/wire/session_config.h"

namespace mocap::client {

CallbackSession::CallbackSession(std::string server, ResponseCallback callback, Options options)
    : server_(std::move(server)), callback_(std::move(callback)), options_(options) {}

CallbackSession::~CallbackSession() {
  bool done = false;
  {
    absl::MutexLock lock(&mutex_);
    done = done_;
  }
  if (!done) context_.TryCancel();
  absl::MutexLock lock(&mutex_);
  mutex_.Await(absl::Condition(&done_));  // gRPC lets go of the reactor at OnDone
}

absl::StatusOr<std::unique_ptr<CallbackSession>> CallbackSession::Open(
    RefinerClient& client, const SessionOptions& options, ResponseCallback callback) {
  return Open(client,
              wire::SessionOpenToProto(options.skeleton, options.refiner,
                                       options.checkpoint_interval_frames, options.sensor),
              std::move(callback), Options{});
}

absl::StatusOr<std::unique_ptr<CallbackSession>> CallbackSession::Open(RefinerClient& client,
                                                                       const v1::SessionOpen& open,
                                                                       ResponseCallback callback,
                                                                       Options options) {
  if (options.max_queued_frames < 1) {
    return absl::InvalidArgumentError("max_queued_frames: must be at least 1");
  }
  if (!std::isfinite(options.open_timeout_s) || options.open_timeout_s <= 0.0) {
    return absl::InvalidArgumentError("open_timeout_s: must be a positive number of seconds");
  }
  std::unique_ptr<CallbackSession> session(
      new CallbackSession(client.server(), std::move(callback), options));
  CallbackSession& s = *session;
  client.PrepareContext(s.context_);
  client.stub_->async()->Refine(&s.context_, &s);
  *s.writing_request_.mutable_open() = open;
  {
    absl::MutexLock lock(&s.mutex_);
    s.write_in_flight_ = true;
  }
  s.StartWrite(&s.writing_request_);
  s.StartRead(&s.read_response_);
  s.StartCall();

  const absl::Time deadline = absl::Now() + absl::Seconds(options.open_timeout_s);
  bool answered = false;
  {
    absl::MutexLock lock(&s.mutex_);
    auto ready = [&s]()
                     ABSL_EXCLUSIVE_LOCKS_REQUIRED(s.mutex_) { return s.has_opened_ || s.done_; };
    answered = s.mutex_.AwaitWithDeadline(absl::Condition(&ready), deadline);
    if (answered && s.has_opened_ && !s.bad_first_) return session;
  }
  // Refused, timed out or answered with something else: end the stream.
  s.context_.TryCancel();
  absl::MutexLock lock(&s.mutex_);
  s.mutex_.Await(absl::Condition(&s.done_));
  if (!answered) {
    return absl::DeadlineExceededError(absl::StrCat(
        "server ", s.server_, ": no SessionOpened within ", options.open_timeout_s, " s"));
  }
  if (s.bad_first_) {
    return absl::InternalError(absl::StrCat(
        "server ", s.server_, ": answered SessionOpen with something other than SessionOpened"));
  }
  if (s.grpc_status_.ok()) {
    return absl::InternalError(
        absl::StrCat("server ", s.server_, ": the stream ended before the session opened"));
  }
  return s.Describe(s.grpc_status_, "opening the session");
}

absl::Status CallbackSession::Describe(const grpc::Status& status, absl::string_view what) const {
  return SessionError(server_, status, what);
}

absl::Status CallbackSession::Send(uint64_t sequence, const motion::Frame& frame) {
  return Send(wire::FrameToProto(sequence, frame));
}

absl::Status CallbackSession::Send(v1::Frame frame) {
  const uint64_t sequence = frame.sequence();
  NextWrite next = NextWrite::kNone;
  {
    absl::MutexLock lock(&mutex_);
    auto room = [this]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_) {
      return queue_.size() < options_.max_queued_frames || done_ || write_failed_;
    };
    mutex_.Await(absl::Condition(&room));
    if (done_ || write_failed_ || close_requested_) {
      // A failed write means the stream broke: OnDone brings the reason.
      if (write_failed_) mutex_.Await(absl::Condition(&done_));
      if (done_ && !grpc_status_.ok()) return Describe(grpc_status_, "session");
      return absl::FailedPreconditionError(absl::StrCat(
          "server ", server_, ": the session has ended; frame ", sequence, " was not sent"));
    }
    *queue_.emplace_back().mutable_frame() = std::move(frame);
    next = TakeNextWriteLocked();
  }
  StartNext(next);
  return absl::OkStatus();
}

absl::Status CallbackSession::Close() {
  NextWrite next = NextWrite::kNone;
  {
    absl::MutexLock lock(&mutex_);
    if (!close_requested_) {
      close_requested_ = true;
      next = TakeNextWriteLocked();
    }
  }
  StartNext(next);
  absl::MutexLock lock(&mutex_);
  mutex_.Await(absl::Condition(&done_));
  return grpc_status_.ok() ? absl::OkStatus() : Describe(grpc_status_, "session");
}

void CallbackSession::Cancel() { context_.TryCancel(); }

bool CallbackSession::ended() const {
  absl::MutexLock lock(&mutex_);
  return done_;
}

absl::Status CallbackSession::final_status() const {
  absl::MutexLock lock(&mutex_);
  if (!done_ || grpc_status_.ok()) return absl::OkStatus();
  return Describe(grpc_status_, "session");
}

size_t CallbackSession::queued_frames() const {
  absl::MutexLock lock(&mutex_);
  return queue_.size();
}

CallbackSession::NextWrite CallbackSession::TakeNextWriteLocked() {
  if (write_in_flight_ || write_failed_ || done_) return NextWrite::kNone;
  if (!queue_.empty()) {
    writing_request_ = std::move(queue_.front());
    queue_.pop_front();
    write_in_flight_ = true;
    return NextWrite::kFrame;
  }
  if (close_requested_ && !writes_done_started_) {
    writes_done_started_ = true;
    write_in_flight_ = true;
    return NextWrite::kWritesDone;
  }
  return NextWrite::kNone;
}

// Started without the mutex held: whether gRPC may complete an operation
// inside the Start call is its business, and a reaction takes the mutex.
void CallbackSession::StartNext(NextWrite next) {
  switch (next) {
    case NextWrite::kFrame:
      StartWrite(&writing_request_);
      break;
    case NextWrite::kWritesDone:
      StartWritesDone();
      break;
    case NextWrite::kNone:
      break;
  }
}

void CallbackSession::OnReadDone(bool ok) {
  if (!ok) return;  // the stream ended; OnDone follows
  bool deliver = true;
  {
    absl::MutexLock lock(&mutex_);
    if (!has_opened_) {
      deliver = false;
      has_opened_ = true;
      if (read_response_.has_opened()) {
        opened_ = read_response_.opened();
      } else {
        bad_first_ = true;  // Open cancels
      }
    }
  }
  if (deliver && callback_) callback_(read_response_);
  read_response_.Clear();
  StartRead(&read_response_);
}

void CallbackSession::OnWriteDone(bool ok) {
  NextWrite next = NextWrite::kNone;
  {
    absl::MutexLock lock(&mutex_);
    write_in_flight_ = false;
    if (!ok) {
      // The stream broke; what is queued cannot be sent.
      write_failed_ = true;
      queue_.clear();
      return;
    }
    next = TakeNextWriteLocked();
  }
  StartNext(next);
}

void CallbackSession::OnWritesDoneDone(bool /*ok*/) {
  absl::MutexLock lock(&mutex_);
  write_in_flight_ = false;
}

void CallbackSession::OnDone(const grpc::Status& status) {
  absl::MutexLock lock(&mutex_);
  grpc_status_ = status;
  done_ = true;
}

}  // namespace mocap::client
