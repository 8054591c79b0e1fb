#include "server/session_stream.h"

#include <new>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"

namespace mocap::server {

SessionStream::SessionStream(Options options, std::unique_ptr<SessionHandler> handler,
                             StreamTransport* transport, WorkerPool* pool, SessionStreamHooks hooks)
    : inbox_capacity_(options.inbox_capacity > 0 ? options.inbox_capacity : 1),
      outbox_capacity_(options.outbox_capacity > 0 ? options.outbox_capacity : 1),
      max_messages_per_run_(options.max_messages_per_run > 0 ? options.max_messages_per_run : 1),
      run_cheap_inline_(options.run_cheap_inline),
      inbox_bytes_limit_(options.inbox_bytes > 0 ? options.inbox_bytes : 1),
      outbox_bytes_limit_(options.outbox_bytes > 0 ? options.outbox_bytes : 1),
      max_message_bytes_(options.max_message_bytes),
      open_timeout_(options.open_timeout),
      idle_timeout_(options.idle_timeout),
      frame_rate_(options.frame_rate),
      session_id_(std::move(options.session_id)),
      transport_(transport),
      pool_(pool),
      hooks_(std::move(hooks)),
      handler_(std::move(handler)) {}

void SessionStream::Start() {
  absl::MutexLock lock(&mutex_);
  start_time_ = last_progress_ = absl::Now();
  MaybeReadLocked();
}

bool SessionStream::CheckTimeouts(absl::Time now) {
  absl::MutexLock lock(&mutex_);
  if (finished_ || end_status_.has_value()) return false;
  if (!any_read_ && now - start_time_ >= open_timeout_) {
    SetEndLocked(absl::DeadlineExceededError(
        absl::StrCat("no SessionOpen within ", absl::FormatDuration(open_timeout_),
                     " of the stream's start (the server's --open_timeout_s)")));
  } else if (now - last_progress_ >= idle_timeout_) {
    SetEndLocked(absl::DeadlineExceededError(absl::StrCat("nothing read or written for ",
                                                          absl::FormatDuration(idle_timeout_),
                                                          " (the server's --idle_timeout_s)")));
  } else {
    return false;
  }
  // A write stuck behind a client that does not read would hold Finish back
  // for good: cancel the call, the write then completes with ok = false.
  if (writing_) transport_->Cancel();
  MaybeFinishLocked();
  return true;
}

bool SessionStream::finished() const {
  absl::MutexLock lock(&mutex_);
  return finished_;
}

void SessionStream::OnReadDone(bool ok) {
  bool run_here = false;
  {
    absl::MutexLock lock(&mutex_);
    reading_ = false;
    last_progress_ = absl::Now();
    if (!ok) {
      // Half-close by the client, or the stream broke (OnCancel says which).
      read_closed_ = true;
      if (!broken_ && !end_status_.has_value()) run_here = ScheduleLocked(/*may_run_here=*/true);
      MaybeFinishLocked();
    } else if (broken_ || end_status_.has_value()) {
      read_buffer_.Clear();  // the stream is ending; the client resends after a resume
      MaybeFinishLocked();
    } else {
      any_read_ = true;
      const int64_t bytes = static_cast<int64_t>(read_buffer_.ByteSizeLong());
      inbox_.push_back({std::move(read_buffer_), last_progress_, bytes});
      inbox_bytes_ += bytes;
      read_buffer_.Clear();
      if (hooks_.on_inbox_change) hooks_.on_inbox_change(+1);
      run_here = ScheduleLocked(/*may_run_here=*/true);
      // Run here: the next read is posted once the result's write has been
      // started (Run does it), so the read's flow-control update leaves in
      // the same sendmsg as the result. Otherwise read on at once.
      if (!run_here) MaybeReadLocked();
    }
  }
  if (run_here) Run(WorkerPool::Priority::kNormal);  // it posts the next read on every way out
}

void SessionStream::OnWriteDone(bool ok) {
  bool run_here = false;
  {
    absl::MutexLock lock(&mutex_);
    writing_ = false;
    last_progress_ = absl::Now();
    if (!ok) {
      // The client is gone; nothing more can be delivered.
      broken_ = true;
      SetEndLocked(absl::CancelledError("the stream broke while writing a response"));
      MaybeFinishLocked();
      return;
    }
    if (!outbox_.empty()) {
      const Outbound& done = outbox_.front();
      if (done.response.has_result() && hooks_.on_result_written) {
        hooks_.on_result_written(last_progress_ - done.read_time);
      }
      PopOutboxFrontLocked();
    }
    if (paused_for_outbox_ && !OutboxFullLocked()) {
      paused_for_outbox_ = false;
      run_here = ScheduleLocked(/*may_run_here=*/true);
    }
    MaybeWriteLocked();
    MaybeFinishLocked();
  }
  if (run_here) Run(WorkerPool::Priority::kNormal);
}

void SessionStream::OnCancel() {
  absl::MutexLock lock(&mutex_);
  broken_ = true;
  SetEndLocked(absl::CancelledError("the stream was cancelled"));
  MaybeFinishLocked();
}

void SessionStream::RequestDrain() {
  absl::MutexLock lock(&mutex_);
  if (draining_ || broken_ || end_status_.has_value()) return;
  draining_ = true;
  ScheduleLocked();
}

void SessionStream::Run(WorkerPool::Priority priority) {
  for (int step = 0;; ++step) {
    Work work = Work::kNone;
    Inbound inbound;
    bool over_rate = false;
    {
      absl::MutexLock lock(&mutex_);
      if (broken_ || end_status_.has_value()) {
        scheduled_ = false;
        return;
      }
      if (step >= max_messages_per_run_) {
        // Yield the worker to other sessions; scheduled_ stays true.
        MaybeReadLocked();
        SubmitLocked(NextPriorityLocked(absl::Now()));
        return;
      }
      if (OutboxFullLocked()) {
        scheduled_ = false;
        paused_for_outbox_ = true;  // OnWriteDone reschedules
        MaybeReadLocked();          // the inbox may still take frames meanwhile
        return;
      }
      if (rate_bound_.has_value() && !draining_ && !inbox_.empty() &&
          inbox_.front().request.has_frame()) {
        // The rule: a frame beyond the bound is served after the sessions
        // within theirs; one within it takes a token. (A drain hands every
        // session over promptly: its last frames run at normal priority.)
        const absl::Time now = absl::Now();
        over_rate = !rate_bound_->Within(now);
        const WorkerPool::Priority wanted =
            over_rate ? WorkerPool::Priority::kLow : WorkerPool::Priority::kNormal;
        if (wanted != priority) {
          MaybeReadLocked();
          SubmitLocked(wanted);  // scheduled_ stays true
          return;
        }
        if (!over_rate) rate_bound_->Take(now);
      }
      if (!inbox_.empty()) {
        inbound = std::move(inbox_.front());
        inbox_.pop_front();
        inbox_bytes_ -= inbound.bytes;
        if (hooks_.on_inbox_change) hooks_.on_inbox_change(-1);
        if (over_rate && hooks_.on_over_rate_frame) hooks_.on_over_rate_frame();
        work = Work::kMessage;
      } else if (draining_) {
        work = Work::kDrain;
      } else if (read_closed_) {
        work = Work::kEnd;
      } else {
        scheduled_ = false;
        return;
      }
    }

    // The heavy part, outside the lock: only this Run touches handler_ and
    // run_out_ (reused: its capacity stays).
    std::vector<v1::RefineResponse>& out = run_out_;
    out.clear();
    absl::Status status;
    // An allocation failure ends this session only; whatever it had appended
    // is dropped (it may be half made).
    try {
      switch (work) {
        case Work::kMessage: {
          const absl::Time start = absl::Now();
          FrameOutcome outcome = FrameOutcome::kRejected;
          status = handler_->Handle(
              inbound.request, absl::ToInt64Microseconds(start - inbound.read_time), out, &outcome);
          if (inbound.request.has_frame() && hooks_.on_frame) {
            hooks_.on_frame(outcome, absl::Now() - start);
          }
          if (inbound.request.has_open() && status.ok() && hooks_.on_opened && !out.empty() &&
              out.front().has_opened()) {
            hooks_.on_opened(out.front().opened());
          }
          break;
        }
        case Work::kDrain:
          handler_->AppendCheckpoint(out);
          status = absl::UnavailableError(
              "the server is draining: reconnect and resume from the last checkpoint");
          break;
        case Work::kEnd:
          handler_->End(out);
          break;
        case Work::kNone:
          break;
      }
    } catch (const std::bad_alloc&) {
      out.clear();
      status = absl::ResourceExhaustedError(
          "the server could not allocate the memory this session needs; the session ends");
    }

    absl::MutexLock lock(&mutex_);
    summary_ = handler_->summary();
    cheap_ = handler_->cheap();
    if (!rate_bound_.has_value() && frame_rate_.factor > 0.0 && handler_->nominal_rate_hz() > 0.0) {
      rate_bound_.emplace(frame_rate_, handler_->nominal_rate_hz(), absl::Now());
    }
    if (broken_) {
      scheduled_ = false;
      return;
    }
    for (v1::RefineResponse& response : out) {
      const int64_t bytes = static_cast<int64_t>(response.ByteSizeLong());
      if (max_message_bytes_ > 0 && bytes > max_message_bytes_) {
        // gRPC would fail the write and the end would look like the client's.
        SetEndLocked(absl::ResourceExhaustedError(
            absl::StrCat("a ", response.has_checkpoint() ? "checkpoint" : "response", " of ", bytes,
                         " bytes is larger than the server's message limit of ", max_message_bytes_,
                         " bytes (--max_message_bytes)")));
        break;
      }
      outbox_.push_back({std::move(response), inbound.read_time, bytes});
      outbox_bytes_ += bytes;
    }
    out.clear();
    if (work == Work::kEnd) {
      SetEndLocked(absl::OkStatus());
    } else if (!status.ok()) {
      SetEndLocked(status);
    }
    MaybeWriteLocked();
    // Write, then read. gRPC 1.51 sends a WINDOW_UPDATE whenever a read is
    // posted with nothing buffered; posted right behind the result's write it
    // leaves in the same sendmsg, so a frame costs the server one sendmsg and
    // the client one wake-up instead of two (docs/benchmarks.md, "Fewer
    // syscalls per frame").
    MaybeReadLocked();
    MaybeFinishLocked();
  }
}

bool SessionStream::ScheduleLocked(bool may_run_here) {
  if (scheduled_ || finished_) return false;
  scheduled_ = true;
  const WorkerPool::Priority priority =
      rate_bound_.has_value() ? NextPriorityLocked(absl::Now()) : WorkerPool::Priority::kNormal;
  if (may_run_here && run_cheap_inline_ && cheap_ && priority == WorkerPool::Priority::kNormal) {
    return true;  // the caller runs it
  }
  SubmitLocked(priority);
  return false;
}

void SessionStream::SubmitLocked(WorkerPool::Priority priority) {
  auto self = shared_from_this();
  if (!pool_->Submit([self, priority] { self->Run(priority); }, priority)) {
    scheduled_ = false;
    SetEndLocked(absl::UnavailableError("the server is shutting down"));
    MaybeFinishLocked();
  }
}

WorkerPool::Priority SessionStream::NextPriorityLocked(absl::Time now) {
  if (!rate_bound_.has_value() || draining_ || inbox_.empty() ||
      !inbox_.front().request.has_frame()) {
    return WorkerPool::Priority::kNormal;
  }
  return rate_bound_->Within(now) ? WorkerPool::Priority::kNormal : WorkerPool::Priority::kLow;
}

void SessionStream::MaybeReadLocked() {
  if (reading_ || read_closed_ || draining_ || broken_ || finished_ || end_status_.has_value()) {
    return;
  }
  if (static_cast<int>(inbox_.size()) >= inbox_capacity_ || inbox_bytes_ >= inbox_bytes_limit_) {
    return;  // flow control pushes back
  }
  reading_ = true;
  transport_->StartRead(&read_buffer_);
}

void SessionStream::MaybeWriteLocked() {
  if (writing_ || finished_ || broken_ || outbox_.empty()) return;
  writing_ = true;
  transport_->StartWrite(&outbox_.front().response);
}

void SessionStream::MaybeFinishLocked() {
  if (finished_ || !end_status_.has_value() || writing_) return;
  if (!broken_ && !outbox_.empty()) return;  // deliver what was produced first
  finished_ = true;
  if (hooks_.on_finish) hooks_.on_finish(*end_status_, summary_);
  transport_->Finish(*end_status_);
}

void SessionStream::SetEndLocked(const absl::Status& status) {
  if (end_status_.has_value()) return;
  end_status_ = status;
  // Frames read after the end are not handled; a resumed session resends them.
  if (!inbox_.empty() && hooks_.on_inbox_change) {
    hooks_.on_inbox_change(-static_cast<int>(inbox_.size()));
  }
  inbox_.clear();
  inbox_bytes_ = 0;
  if (broken_) {
    // Nothing more can be delivered; the message in flight stays until its
    // OnWriteDone (gRPC holds a pointer to it).
    while (outbox_.size() > (writing_ ? 1u : 0u)) {
      outbox_bytes_ -= outbox_.back().bytes;
      outbox_.pop_back();
    }
  }
}

bool SessionStream::OutboxFullLocked() const {
  return static_cast<int>(outbox_.size()) >= outbox_capacity_ ||
         outbox_bytes_ >= outbox_bytes_limit_;
}

void SessionStream::PopOutboxFrontLocked() {
  outbox_bytes_ -= outbox_.front().bytes;
  outbox_.pop_front();
}

}  // namespace mocap::server
