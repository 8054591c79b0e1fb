// AsyncSession: a capture session on gRPC's completion-queue API, driven
// entirely by the one thread that owns the queue (the load test's event
// loops). No mutex and no thread hand-off: the owner's thread starts every
// operation and handles every completion, so a loop thread that waits in
// CompletionQueue::AsyncNext until its next send is due is also the thread
// that polls the sockets. With the callback API every completion is a
// hand-off to one of gRPC's two "nexting" threads and every send a wake-up of
// its own; on a small machine those context switches, not the bytes, are
// most of a frame's client CPU (docs/benchmarks.md, "Load test").
//
// Reads follow the frames: while a frame written has no result yet a read
// is posted; once every result has arrived the next read waits for the next
// Send (or Close, Cancel) and is posted right behind that frame's write. Why:
// gRPC 1.51 sends a stream's WINDOW_UPDATE whenever a read is posted with
// nothing buffered, and a read posted right behind a write leaves in that
// write's sendmsg; posted after each result it costs a sendmsg of its own and
// the server a wake-up (docs/benchmarks.md, "Fewer syscalls per frame"). The
// cost: a message the server sends on its own while every result is in (a
// drain's checkpoint and status) is seen with the next Send, Close or Cancel.
//
// Lifecycle: Start issues the call; the first response must be
// SessionOpened (Listener::OnOpened), later ones go to OnResponse; Send
// queues a frame (written one at a time, in order); Close half-closes after
// the queued frames; OnEnded brings the final status exactly once. The
// session may be destroyed only once idle() (every operation has come back
// from the queue) — after OnEnded, or after Cancel and draining the queue.
//
//   grpc::CompletionQueue cq;
//   auto session = AsyncSession::Start(client, &cq, open, &listener);
//   session->Send(/*sequence=*/1, frame);
//   void* tag; bool ok;
//   while (cq.Next(&tag, &ok)) AsyncSession::Dispatch(tag, ok);  // the owner's loop
#ifndef MOCAP_CLIENT_LIB_ASYNC_SESSION_H_
#define MOCAP_CLIENT_LIB_ASYNC_SESSION_H_

#include <cstdint>
#include <deque>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "client/lib/refiner_client.h"
#include "core/motion/motion.h"
#include "grpcpp/client_context.h"
#include "grpcpp/completion_queue.h"
#include "grpcpp/support/async_stream.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"

namespace mocap::client {

class AsyncSession final {
 public:
  // Called on the owner's thread from Dispatch; must not destroy the session
  // (OnEnded may mark it for destruction: it is idle once OnEnded returns).
  class Listener {
   public:
    virtual ~Listener() = default;
    virtual void OnOpened(AsyncSession& session, const v1::SessionOpened& opened) = 0;
    virtual void OnResponse(AsyncSession& session, const v1::RefineResponse& response) = 0;
    // The stream ended: the server's status (INTERNAL if it answered the
    // SessionOpen with something else, CANCELLED after Cancel).
    virtual void OnEnded(AsyncSession& session, const absl::Status& status) = 0;
  };

  // Not copyable or movable: its tags are on the completion queue.
  AsyncSession(const AsyncSession&) = delete;
  AsyncSession& operator=(const AsyncSession&) = delete;
  ~AsyncSession() = default;  // only once idle()

  // Starts the stream on client's channel with cq (client, cq and listener
  // outlive the session) and sends open once the call has started.
  static std::unique_ptr<AsyncSession> Start(RefinerClient& client, grpc::CompletionQueue* cq,
                                             const v1::SessionOpen& open, Listener* listener);

  // Queues a frame behind the others (a frame queued before SessionOpened
  // is written after the open). Ignored once the stream is breaking or after
  // Close.
  void Send(uint64_t sequence, const motion::Frame& frame);
  void Send(v1::Frame frame);
  // Half-closes after the queued frames. Idempotent.
  void Close();
  // Ends the stream now; OnEnded follows with CANCELLED (or the server's
  // status if it had already finished).
  void Cancel();

  bool opened() const { return opened_; }
  bool ended() const { return ended_; }
  // No operation of this session is on the queue: it may be destroyed.
  bool idle() const { return in_flight_ == 0 && (ended_ || !started_); }
  size_t queued_frames() const { return queue_.size(); }
  // A read is on the queue (see the class comment for when one waits).
  bool read_posted() const { return read_in_flight_; }
  // A frame's write is on the queue (the next Send queues behind it).
  bool writing() const { return write_in_flight_; }

  // Handles one completion from the owner's queue; every tag on a queue that
  // AsyncSessions use comes from one of them.
  static void Dispatch(void* tag, bool ok);

 private:
  enum class Op { kStart, kRead, kWrite, kWritesDone, kFinish };
  struct Tag {
    AsyncSession* session;
    Op op;
  };

  AsyncSession(std::string server, Listener* listener);
  void Handle(Op op, bool ok);
  void MaybeWrite();
  // Writes writing_ (a frame) and posts the deferred read right behind it.
  void WriteFrame();
  void StartRead();
  void StartFinish();

  const std::string server_;
  Listener* const listener_;
  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientAsyncReaderWriter<v1::RefineRequest, v1::RefineResponse>> stream_;
  Tag start_tag_{this, Op::kStart};
  Tag read_tag_{this, Op::kRead};
  Tag write_tag_{this, Op::kWrite};
  Tag writes_done_tag_{this, Op::kWritesDone};
  Tag finish_tag_{this, Op::kFinish};

  v1::RefineRequest open_request_;
  v1::RefineRequest writing_;  // the write in flight (gRPC has serialised it by then)
  v1::RefineResponse reading_;
  std::deque<v1::RefineRequest> queue_;
  grpc::Status status_;

  int in_flight_ = 0;  // operations on the queue
  // Frames written minus results received: while positive a read stays
  // posted; at zero the next read is posted with the next frame.
  int64_t unanswered_ = 0;
  bool read_in_flight_ = false;
  bool started_ = false;
  bool call_started_ = false;  // kStart came back ok
  bool write_in_flight_ = false;
  bool close_requested_ = false;
  bool writes_done_started_ = false;
  bool broken_ = false;  // a write, the start or the read side failed
  bool opened_ = false;
  bool bad_first_ = false;  // the first response was not SessionOpened
  bool finishing_ = false;
  bool ended_ = false;
};

}  // namespace mocap::client

#endif  // MOCAP_CLIENT_LIB_ASYNC_SESSION_H_
