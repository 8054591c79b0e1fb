// SessionStream: one stream's flow between the gRPC reactor and the session,
// with a bounded inbox and a bounded outbox. No gRPC in here: the reactor
// implements StreamTransport, so the flow is tested with a fake.
//
//   reactor OnReadDone ──► inbox (≤ inbox_capacity) ──► Run: Session ──► outbox
//        ▲  StartRead only while the inbox has room        (≤ outbox_capacity)
//        └──────────── flow control pushes back ──────────────┘      │
//   reactor OnWriteDone ◄── one StartWrite at a time from the head ──┘
//
// Where Run happens (the rule): when `run_cheap_inline` is set, the session
// says its messages are cheap (SessionHandler::cheap: no optimiser, tens of
// µs) and no Run is in progress, the reaction that made work (a read, a
// write that unpaused a full outbox, the half-close) runs it right there,
// on gRPC's callback thread: no hand-off to the pool, no wake-up, and the
// result's StartWrite leaves from the thread that read the frame. Such a run
// handles at most max_messages_per_run messages before it moves to the pool,
// so a gRPC thread is never held for more than a few hundred µs. Expensive
// sessions (DE: milliseconds per frame), the SessionOpen (the method is not
// known before it), drains and every continuation go to the WorkerPool, so
// heavy work never blocks gRPC's threads.
//
// Frame-rate bound (the rule for who is served first): once the session is
// open, its frames are counted against a FrameRateBound of its nominal rate
// (frame_rate_bound.h; Options::frame_rate, off when factor is 0 or the rate is
// unknown). A frame within the bound runs as above; a frame beyond it is never
// run inline and its Run goes to the pool as WorkerPool::Priority::kLow, served
// after the sessions within their bounds, on threads at the lowest OS priority.
// The check is made before each frame is taken from the inbox; a Run whose
// next frame changes side re-queues itself at the other priority. A drain
// runs at normal priority (the session must hand over before the deadline). Nothing is
// refused or dropped and the order of a session's messages is kept.
//
// Reads and writes in an inline run: the frame's result is written first and
// the next read posted after it (why: session_stream.cc, "Write, then
// read"); on the pool the next read is posted at once, before the frame is
// handled.
//
// Bounds (docs/reliability.md lists them with their defaults): the inbox
// holds at most inbox_capacity messages and inbox_bytes bytes, the outbox
// outbox_capacity messages and outbox_bytes bytes (one message always fits,
// so a checkpoint larger than the byte bound still goes out);
// a response larger than max_message_bytes is never written: the session
// ends with RESOURCE_EXHAUSTED naming the limit (gRPC would otherwise fail
// the write and the session would look cancelled by the client). An
// allocation failure (std::bad_alloc) while the handler works ends only this
// session, with RESOURCE_EXHAUSTED. CheckTimeouts (called by the service
// about once a second) ends a stream that sent nothing within open_timeout,
// or on which nothing was read or written for idle_timeout, with
// DEADLINE_EXCEEDED; a write stuck behind a client that does not read is
// cancelled (StreamTransport::Cancel) so that the stream can finish.
//
// Rules it keeps (gRPC callback API): at most one read and one write in
// flight; Finish exactly once, never with a write in flight, and nothing
// after it; one Run at a time per stream, so a session's messages are
// handled in order. A full inbox stops reading; a full outbox pauses the
// session until writes drain it. Nothing is dropped, except on cancellation.
//
// Every call into the transport is made with the stream's mutex held; the
// callback API never runs a reaction inline from a Start call, and the
// transport must not call back into the stream synchronously. Run never
// holds the mutex while the handler works.
//
//   auto stream = std::make_shared<SessionStream>(options, std::make_unique<Session>(...),
//                                                 transport, pool, hooks);
//   stream->Start();                 // issues the first read
//   // reactor: stream->OnReadDone(ok); stream->OnWriteDone(ok); stream->OnCancel();
#ifndef MOCAP_SERVER_SESSION_STREAM_H_
#define MOCAP_SERVER_SESSION_STREAM_H_

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "mocap/refine/v1/refiner.pb.h"
#include "server/frame_rate_bound.h"
#include "server/session_handler.h"
#include "server/worker_pool.h"

namespace mocap::server {

// What the stream needs from the gRPC reactor. Each call starts an
// asynchronous operation whose completion comes back as OnReadDone /
// OnWriteDone; Finish ends the RPC.
class StreamTransport {
 public:
  virtual ~StreamTransport() = default;
  virtual void StartRead(v1::RefineRequest* request) = 0;
  // The message stays valid and unchanged until OnWriteDone.
  virtual void StartWrite(const v1::RefineResponse* response) = 0;
  virtual void Finish(const absl::Status& status) = 0;
  // Cancels the call (a stuck write then completes with ok = false).
  virtual void Cancel() {}
};

// Observers for metrics and logs; any may be empty. They must be cheap and
// must not call into the stream: they may run with its mutex held.
struct SessionStreamHooks {
  // The session opened (called on the worker).
  std::function<void(const v1::SessionOpened& opened)> on_opened;
  // A Frame was handled; processing = the worker's time on it.
  std::function<void(FrameOutcome outcome, absl::Duration processing)> on_frame;
  // A RefinedFrame finished writing, end_to_end after the Frame whose push
  // produced it was read (the same frame unless a lag delays results).
  std::function<void(absl::Duration end_to_end)> on_result_written;
  // Frames in the inbox changed by delta (+1 read, -1 taken or discarded).
  std::function<void(int delta)> on_inbox_change;
  // A Frame beyond the session's frame-rate bound was taken to be handled
  // (at WorkerPool::Priority::kLow).
  std::function<void()> on_over_rate_frame;
  // Finish is being called with this status; summary = the session's counters.
  std::function<void(const absl::Status& status, const v1::SessionSummary& summary)> on_finish;
};

class SessionStream final : public std::enable_shared_from_this<SessionStream> {
 public:
  struct Options {
    std::string session_id;         // for logs
    int inbox_capacity = 64;        // frames read and not yet handled
    int outbox_capacity = 64;       // responses produced and not yet written
    int max_messages_per_run = 16;  // then the run yields (to the pool) for other sessions
    // Handle a cheap session's messages on the reaction thread that produced
    // them (see the rule above); false: every message goes to the pool.
    bool run_cheap_inline = false;
    int64_t inbox_bytes = 256 << 10;  // serialised bytes of frames read, not yet handled
    int64_t outbox_bytes = 1 << 20;   // serialised bytes of responses not yet written
    int64_t max_message_bytes = 0;    // a larger response ends the session; 0 = no check
    // No message within open_timeout of Start, or no read or write completed
    // for idle_timeout: DEADLINE_EXCEEDED. InfiniteDuration = never.
    absl::Duration open_timeout = absl::InfiniteDuration();
    absl::Duration idle_timeout = absl::InfiniteDuration();
    // The frame-rate bound against the session's nominal rate; factor 0 = none.
    FrameRateBound::Options frame_rate = {/*factor=*/0.0, /*burst_s=*/2.0};
  };

  // Not copyable or movable: the transport and the pool point at it.
  SessionStream(const SessionStream&) = delete;
  SessionStream& operator=(const SessionStream&) = delete;

  // transport and pool must outlive every call into the stream; the stream
  // stops calling the transport once it has called Finish. handler runs on
  // the pool, one message at a time, in read order.
  SessionStream(Options options, std::unique_ptr<SessionHandler> handler,
                StreamTransport* transport, WorkerPool* pool, SessionStreamHooks hooks);

  // Issues the first read. Call once, after construction.
  void Start();

  // Reactions.
  void OnReadDone(bool ok);
  void OnWriteDone(bool ok);
  void OnCancel();

  // Server drain: stop reading, handle what is in the inbox, send a final
  // Checkpoint, then finish with UNAVAILABLE. Ignored once finishing.
  void RequestDrain();

  // Ends the stream with DEADLINE_EXCEEDED if a timeout of Options passed by
  // `now`; true if it did. Thread-safe; the service calls it periodically.
  bool CheckTimeouts(absl::Time now);

  // True once Finish has been called on the transport.
  bool finished() const;
  const std::string& session_id() const { return session_id_; }

 private:
  // One unit of worker work.
  enum class Work { kNone, kMessage, kDrain, kEnd };
  struct Inbound {
    v1::RefineRequest request;
    absl::Time read_time;
    int64_t bytes = 0;  // request.ByteSizeLong()
  };
  struct Outbound {
    v1::RefineResponse response;
    absl::Time read_time;  // of the Frame it answers; InfinitePast for others
    int64_t bytes = 0;     // response.ByteSizeLong()
  };

  // The worker's step loop; one Run at a time per stream. priority: the
  // queue it was taken from (kNormal for an inline run).
  void Run(WorkerPool::Priority priority);
  // Arranges a Run unless one is queued or running. With may_run_here, a
  // cheap session's Run within its frame-rate bound is left to the caller
  // (returns true: call Run() after releasing the mutex); otherwise it goes
  // to the pool.
  bool ScheduleLocked(bool may_run_here = false) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  // Queues Run at `priority`; ends the stream if the pool is stopping.
  void SubmitLocked(WorkerPool::Priority priority) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  // kLow when the inbox's next message is a Frame beyond the bound.
  WorkerPool::Priority NextPriorityLocked(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  void MaybeReadLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  void MaybeWriteLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  void MaybeFinishLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  // Decides the final status once; later calls keep the first.
  void SetEndLocked(const absl::Status& status) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  // The outbox is at its message or byte bound.
  bool OutboxFullLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  void PopOutboxFrontLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);

  const int inbox_capacity_;
  const int outbox_capacity_;
  const int max_messages_per_run_;
  const bool run_cheap_inline_;
  const int64_t inbox_bytes_limit_;
  const int64_t outbox_bytes_limit_;
  const int64_t max_message_bytes_;
  const absl::Duration open_timeout_;
  const absl::Duration idle_timeout_;
  const FrameRateBound::Options frame_rate_;
  const std::string session_id_;
  StreamTransport* const transport_;
  WorkerPool* const pool_;
  const SessionStreamHooks hooks_;

  // Touched only by Run(), which never runs twice at once (scheduled_).
  const std::unique_ptr<SessionHandler> handler_;
  std::vector<v1::RefineResponse> run_out_;  // one step's responses

  // Filled by the transport while a read is in flight (reading_), moved into
  // the inbox by OnReadDone; never touched by two threads at once.
  v1::RefineRequest read_buffer_;

  mutable absl::Mutex mutex_;
  std::deque<Inbound> inbox_ ABSL_GUARDED_BY(mutex_);
  std::deque<Outbound> outbox_ ABSL_GUARDED_BY(mutex_);  // front is in flight when writing_
  int64_t inbox_bytes_ ABSL_GUARDED_BY(mutex_) = 0;      // sum of inbox_[*].bytes
  int64_t outbox_bytes_ ABSL_GUARDED_BY(mutex_) = 0;     // sum of outbox_[*].bytes
  absl::Time start_time_ ABSL_GUARDED_BY(mutex_);        // Start()
  absl::Time last_progress_ ABSL_GUARDED_BY(mutex_);     // last read or write completed
  bool any_read_ ABSL_GUARDED_BY(mutex_) = false;        // a message arrived
  bool reading_ ABSL_GUARDED_BY(mutex_) = false;         // a read is in flight
  bool read_closed_ ABSL_GUARDED_BY(mutex_) = false;     // no more reads (half-close or error)
  bool writing_ ABSL_GUARDED_BY(mutex_) = false;         // a write is in flight
  bool scheduled_ ABSL_GUARDED_BY(mutex_) = false;       // Run queued or running
  bool draining_ ABSL_GUARDED_BY(mutex_) = false;
  bool broken_ ABSL_GUARDED_BY(mutex_) = false;             // cancelled or a write failed
  bool finished_ ABSL_GUARDED_BY(mutex_) = false;           // Finish called
  bool paused_for_outbox_ ABSL_GUARDED_BY(mutex_) = false;  // Run stopped on a full outbox
  bool cheap_ ABSL_GUARDED_BY(mutex_) = false;              // handler_->cheap() after the last step
  std::optional<absl::Status> end_status_ ABSL_GUARDED_BY(mutex_);
  // Set once the session has opened with a known rate (and a factor > 0).
  std::optional<FrameRateBound> rate_bound_ ABSL_GUARDED_BY(mutex_);
  v1::SessionSummary summary_ ABSL_GUARDED_BY(mutex_);  // copied from handler_ after each step
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_SESSION_STREAM_H_
