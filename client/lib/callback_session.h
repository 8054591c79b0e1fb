// CallbackSession: a capture session on gRPC's callback API
// (ClientBidiReactor), for clients that run many sessions at once (the load
// test): no thread of its own and a Send that does not wait for the network.
//
// Send queues the frame and returns; the reactor keeps one write in flight
// and starts the next from OnWriteDone. When the queue holds
// max_queued_frames (the server pushes back), Send waits for room, so a
// session's memory stays bounded. Responses reach the callback on gRPC's
// callback threads, in the order the server sent them; the callback must
// return quickly (it delays the other sessions' callbacks). Close queues the
// half-close behind the frames, waits until the server has finished and
// returns its status. Same errors as ClientSession (they name the server).
// ClientSession (refiner_client.h) stays the simple blocking API for a
// station; both speak the same protocol.
//
//   auto client = RefinerClient::Connect(connection);
//   auto session = CallbackSession::Open(**client, SessionOptions{}, callback);
//   (*session)->Send(/*sequence=*/1, frame);      // queued, returns at once
//   absl::Status status = (*session)->Close();
#ifndef MOCAP_CLIENT_LIB_CALLBACK_SESSION_H_
#define MOCAP_CLIENT_LIB_CALLBACK_SESSION_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "client/lib/refiner_client.h"
#include "core/motion/motion.h"
#include "grpcpp/client_context.h"
#include "grpcpp/support/client_callback.h"
#include "mocap/refine/v1/refiner.grpc.pb.h"

namespace mocap::client {

class CallbackSession final
    : public grpc::ClientBidiReactor<v1::RefineRequest, v1::RefineResponse> {
 public:
  struct Options {
    // Frames queued (not yet written) before Send waits for room, ≥ 1.
    size_t max_queued_frames = 1024;
    // How long Open waits for SessionOpened, seconds, > 0.
    double open_timeout_s = 10.0;
  };

  // Not copyable or movable: gRPC points at it until OnDone.
  CallbackSession(const CallbackSession&) = delete;
  CallbackSession& operator=(const CallbackSession&) = delete;
  // Cancels the stream if it has not ended, and waits for gRPC to let go.
  ~CallbackSession() override;

  // Starts the stream on client's channel, sends the SessionOpen and waits
  // for SessionOpened. The server's refusal comes back as the error. client
  // must outlive the session. callback may be empty (responses are dropped).
  static absl::StatusOr<std::unique_ptr<CallbackSession>> Open(RefinerClient& client,
                                                               const v1::SessionOpen& open,
                                                               ResponseCallback callback,
                                                               Options options);
  static absl::StatusOr<std::unique_ptr<CallbackSession>> Open(RefinerClient& client,
                                                               const SessionOptions& options,
                                                               ResponseCallback callback);

  const v1::SessionOpened& opened() const { return opened_; }

  // Queues one frame (waits only while max_queued_frames are queued). Once
  // the stream has ended: its final status (an error; FAILED_PRECONDITION if
  // it ended OK or after Close).
  absl::Status Send(uint64_t sequence, const motion::Frame& frame);
  absl::Status Send(v1::Frame frame);

  // Half-closes after the queued frames, waits for the end and returns the
  // final status. Idempotent.
  absl::Status Close();
  // Ends the stream now (the server sees a cancellation).
  void Cancel();

  // True once the stream has ended (OnDone ran).
  bool ended() const;
  // The final status once ended (OK before).
  absl::Status final_status() const;
  // Frames queued and not yet handed to gRPC.
  size_t queued_frames() const;

  // gRPC reactions (do not call).
  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnWritesDoneDone(bool ok) override;
  void OnDone(const grpc::Status& status) override;

 private:
  CallbackSession(std::string server, ResponseCallback callback, Options options);
  absl::Status Describe(const grpc::Status& status, absl::string_view what) const;
  // Takes the next write (a frame, or the half-close) if none is in flight;
  // the caller starts it after releasing the mutex.
  enum class NextWrite { kNone, kFrame, kWritesDone };
  NextWrite TakeNextWriteLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mutex_);
  void StartNext(NextWrite next);

  const std::string server_;
  const ResponseCallback callback_;
  const Options options_;
  grpc::ClientContext context_;
  v1::SessionOpened opened_;  // written before Open returns, then read-only

  // Owned by the one operation in flight of each kind.
  v1::RefineRequest writing_request_;
  v1::RefineResponse read_response_;

  mutable absl::Mutex mutex_;
  std::deque<v1::RefineRequest> queue_ ABSL_GUARDED_BY(mutex_);
  bool write_in_flight_ ABSL_GUARDED_BY(mutex_) = false;
  bool close_requested_ ABSL_GUARDED_BY(mutex_) = false;
  bool writes_done_started_ ABSL_GUARDED_BY(mutex_) = false;
  bool write_failed_ ABSL_GUARDED_BY(mutex_) = false;
  bool has_opened_ ABSL_GUARDED_BY(mutex_) = false;  // the first response came
  bool bad_first_ ABSL_GUARDED_BY(mutex_) = false;   // ... and it was not SessionOpened
  bool done_ ABSL_GUARDED_BY(mutex_) = false;        // OnDone ran
  grpc::Status grpc_status_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace mocap::client

#endif  // MOCAP_CLIENT_LIB_CALLBACK_SESSION_H_
