// ResumingSession: a capture session that survives a broken stream.
//
// It keeps every frame sent after the last Checkpoint the server sent. When
// the stream breaks (the server was killed or drained, the connection was
// cut: UNAVAILABLE, ABORTED, UNKNOWN, INTERNAL, CANCELLED by the other side),
// it reconnects, to the same or the next server of the list, with the bounded
// exponential backoff and jitter of ResumePolicy (resume_policy.h),
// opens with that checkpoint (SessionOpen.resume_checkpoint; a fresh session
// when none came yet) and resends the kept frames; the server ignores the
// ones the checkpoint already holds. Results reach the callback once per
// sequence, in order: a result whose sequence is not above the last one
// delivered (re-sent by the resumed session) is dropped. Checkpoints and the
// summary reach the callback too.
//
//   FailoverOptions failover;  failover.servers = {"10.0.0.1:50051", "10.0.0.2:50051"};
//   auto session = ResumingSession::Open(connection, failover, session_options, callback);
//   for (...) (*session)->Send(sequence, frame);   // reconnects inside when needed
//   absl::Status status = (*session)->Close();
#ifndef MOCAP_CLIENT_LIB_RESUMING_SESSION_H_
#define MOCAP_CLIENT_LIB_RESUMING_SESSION_H_

#include <cstdint>
#include <deque>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "client/lib/refiner_client.h"
#include "client/lib/resume_policy.h"

namespace mocap::client {

// The resume policy (max_attempts, the backoff and its jitter: ResumePolicy)
// and where and how long to try.
struct FailoverOptions : ResumePolicy {
  // HOST:PORT of every replica, tried in turn from the one that failed.
  // Empty = ConnectionOptions.server only.
  std::vector<std::string> servers;
  double connect_timeout_s = 2.0;  // per attempt, seconds, > 0
  // Open gives up once this long has passed without a session, over every
  // attempt and server, seconds; 0 = only max_attempts bounds it. A resume
  // after a break is bounded by max_attempts alone.
  double open_timeout_s = 0.0;
  uint64_t jitter_seed = 1;  // seeds the jitter draws

  // INVALID_ARGUMENT naming the field (ResumePolicy's and these).
  absl::Status Validate() const;
};

// Splits "a:1, b:2" into its servers (spaces trimmed, empty parts dropped).
std::vector<std::string> SplitServers(const std::string& servers);

class ResumingSession final {
 public:
  ResumingSession(const ResumingSession&) = delete;
  ResumingSession& operator=(const ResumingSession&) = delete;
  ~ResumingSession();

  // Connects to the first reachable server and opens the session (retrying
  // as after a break, within failover.open_timeout_s). A refusal that is not
  // retryable comes back as is; no server reached in time is UNAVAILABLE
  // with one line naming the servers tried and what to check.
  static absl::StatusOr<std::unique_ptr<ResumingSession>> Open(const ConnectionOptions& connection,
                                                               const FailoverOptions& failover,
                                                               const SessionOptions& session,
                                                               ResponseCallback callback);

  // The description of the first session opened.
  const v1::SessionOpened& opened() const { return opened_; }

  // Sends one frame, reconnecting and resending when the stream broke.
  absl::Status Send(uint64_t sequence, const motion::Frame& frame);
  absl::Status Send(v1::Frame frame);
  // Half-closes and waits for the rest; resumes and closes again when the
  // stream broke before the summary.
  absl::Status Close();

  int reconnects() const;      // successful resumes so far
  std::string server() const;  // the server of the current stream
  size_t kept_frames() const;  // frames kept for a resend (sent after the last checkpoint)

 private:
  ResumingSession(ConnectionOptions connection, FailoverOptions failover, v1::SessionOpen open,
                  ResponseCallback callback);
  // Opens a stream on some server (resuming if a checkpoint is known) and
  // resends the kept frames; up to max_attempts tries.
  // timeout_s > 0 bounds the whole of it (Open).
  absl::Status Reconnect(const absl::Status& why, bool advance_first, double timeout_s = 0.0);
  absl::Status TryOnce(const std::string& server, double connect_timeout_s, bool* connected);
  void OnResponse(const v1::RefineResponse& response);

  const ConnectionOptions connection_;
  const FailoverOptions failover_;
  const v1::SessionOpen open_;
  const ResponseCallback callback_;
  std::vector<std::string> servers_;
  size_t server_index_ = 0;
  std::mt19937_64 jitter_rng_;
  v1::SessionOpened opened_;
  bool has_opened_ = false;
  int reconnects_ = 0;
  bool closing_ = false;

  // The current stream; the client is kept alive with its session.
  std::unique_ptr<RefinerClient> client_;
  std::unique_ptr<ClientSession> session_;

  mutable absl::Mutex mutex_;
  std::deque<v1::Frame> kept_ ABSL_GUARDED_BY(mutex_);  // sent after the last checkpoint
  std::string checkpoint_ ABSL_GUARDED_BY(mutex_);      // Checkpoint.state; empty = none yet
  uint64_t checkpoint_sequence_ ABSL_GUARDED_BY(mutex_) = 0;
  uint64_t delivered_ ABSL_GUARDED_BY(mutex_) =
      0;  // highest result sequence delivered + 1; 0 = none
  bool summary_seen_ ABSL_GUARDED_BY(mutex_) = false;
  std::string current_server_ ABSL_GUARDED_BY(mutex_);
};

}  // namespace mocap::client

#endif  // MOCAP_CLIENT_LIB_RESUMING_SESSION_H_
