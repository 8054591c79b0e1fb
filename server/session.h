// Session: the logic of one capture session, message in, messages out, with
// no sockets and no threads (SessionStream runs it on a worker).
//
//   SessionOpen           -> SessionOpened          (once; a second -> FAILED_PRECONDITION)
//   Frame before open     -> FAILED_PRECONDITION
//   Frame, sequence <= last seen -> ignored, counted (resending is idempotent)
//   Frame, wrong shape    -> INVALID_ARGUMENT naming the sequence
//   Frame                 -> 0 or 1 RefinedFrame (+ a Checkpoint every N frames)
//   End (client closed)   -> the lag window's RefinedFrames, SessionSummary
//   Drain (server stops)  -> a final Checkpoint
// A non-OK status from Handle ends the stream; what was appended before it
// is still sent, so nothing valid is lost.
//
//   Session session({.session_id = "s-1"});
//   std::vector<v1::RefineResponse> out;
//   absl::Status status = session.Handle(request, /*queue_us=*/0, out);
//   session.End(out);   // after the last request
#ifndef MOCAP_SERVER_SESSION_H_
#define MOCAP_SERVER_SESSION_H_

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "core/pipeline/refiner.h"
#include "mocap/refine/v1/refiner.pb.h"
#include "proto/wire/frame_conversion.h"
#include "proto/wire/session_config.h"
#include "server/checkpoint_state.h"
#include "server/session_handler.h"
#include "server/session_memory_budget.h"

namespace mocap::server {

// The longest fixed-lag window (frames) of a session that counts as cheap:
// the smoother costs about 61 µs per frame at 10 (docs/benchmarks.md).
inline constexpr int kMaxInlineLagFrames = 10;

class Session final : public SessionHandler {
 public:
  struct Options {
    std::string session_id;       // appears in SessionOpened and the logs
    wire::OpenDefaults defaults;  // for fields the client leaves unset
    wire::FrameLimits limits;     // what counts as an absurd coordinate
    uint32_t inbox_capacity = 0;  // reported in SessionOpened
    // A configuration whose largest Checkpoint response (WorstCaseCheckpointBytes)
    // exceeds this is refused at open (INVALID_ARGUMENT naming the limit,
    // --max_checkpoint_bytes), so every checkpoint of an admitted session fits
    // the message limit and its memory is bounded; 0 = no check.
    int64_t max_checkpoint_bytes = 0;
    // Checkpoint bytes per refined frame: a checkpoint interval below
    // WorstCaseCheckpointBytes / this is refused at open; 0 = no check.
    int64_t max_checkpoint_bytes_per_frame = 0;
    // HMAC key of checkpoints (CheckpointState); empty = unauthenticated.
    std::string checkpoint_key;
    // The server-wide budget the session's charge (SessionCharge of its
    // worst-case checkpoint and the stream's bounds below) is reserved from
    // at open, until the Session is destroyed; a SessionOpen beyond it is
    // RESOURCE_EXHAUSTED. Null = no budget. Must outlive the Session.
    SessionMemoryBudget* memory_budget = nullptr;
    int64_t inbox_bytes = 0;  // SessionStream's bounds, bytes
    int64_t outbox_bytes = 0;
    int64_t http2_stream_window_bytes = 0;  // the server's per-stream window
  };

  // Not copyable (the id is unique); movable.
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  Session(Session&&) = default;
  Session& operator=(Session&&) = default;
  ~Session() override = default;

  explicit Session(Options options);

  // Handles one client message. queue_us is how long it waited in the inbox
  // (reported in RefinedFrame.timing). `outcome`, when given, says what
  // became of a Frame.
  absl::Status Handle(const v1::RefineRequest& request, int64_t queue_us,
                      std::vector<v1::RefineResponse>& out,
                      FrameOutcome* outcome = nullptr) override;

  // The client half-closed: appends the frames the lag window still holds
  // and the SessionSummary. Nothing after it.
  void End(std::vector<v1::RefineResponse>& out) override;

  // Appends a Checkpoint of the current state (nothing before open).
  void AppendCheckpoint(std::vector<v1::RefineResponse>& out) override;

  bool is_open() const { return refiner_.has_value(); }
  const std::string& session_id() const { return options_.session_id; }
  // The resolved method name once open ("" before).
  const std::string& method_name() const { return method_name_; }
  const std::string& skeleton_name() const { return skeleton_name_; }
  const v1::SessionSummary& summary() const override { return summary_; }
  // Open with a method without differential evolution (a DE frame costs
  // milliseconds; every other method tens of microseconds): the method's
  // MethodSpec::cost (core/pipeline/method_spec.h).
  // A lag window of more than kMaxInlineLagFrames frames is not cheap either
  // (the fixed-lag smoother's cost grows with it: about 0.9 ms per cmu21
  // frame at 144 frames).
  bool cheap() const override { return cheap_; }
  double nominal_rate_hz() const override { return nominal_rate_hz_; }
  // The bytes reserved from Options::memory_budget (0 before open or without one).
  int64_t reserved_memory_bytes() const { return memory_.bytes(); }
  // The serialised size of the largest Checkpoint response this open session
  // can make: its refiner state (fixed in size for a configuration) with
  // every lag-window input pending, each with every problem counter at its
  // maximum, and every summary counter at its maximum. 0 before open.
  int64_t WorstCaseCheckpointBytes() const;

 private:
  absl::Status Open(const v1::SessionOpen& open, std::vector<v1::RefineResponse>& out);
  absl::Status Refine(const v1::Frame& frame, int64_t queue_us,
                      std::vector<v1::RefineResponse>& out, FrameOutcome& outcome);
  // The CheckpointState of now.
  CheckpointState MakeCheckpointState() const;
  // Converts refined frames into responses, attaching each input's problems and timing.
  void EmitResults(absl::Span<const pipeline::RefinedFrame> refined, int64_t processing_us,
                   std::vector<v1::RefineResponse>& out);

  // An input frame whose result has not been emitted yet (lag window).
  struct Pending {
    uint64_t sequence = 0;
    int64_t queue_us = 0;
    v1::InputProblems problems;
  };

  Options options_;
  std::optional<pipeline::Refiner> refiner_;
  int joint_count_ = 0;
  std::string method_name_;
  std::string skeleton_name_;
  uint32_t checkpoint_interval_frames_ = 0;
  bool cheap_ = false;
  double nominal_rate_hz_ = 0.0;
  SessionMemoryBudget::Reservation memory_;
  std::optional<uint64_t> last_sequence_;
  std::optional<int64_t> last_capture_time_us_;
  uint32_t frames_since_checkpoint_ = 0;
  std::deque<Pending> pending_;
  pipeline::RefinedFrame refined_frame_;         // reused per frame: Push allocates nothing
  std::vector<pipeline::RefinedFrame> refined_;  // End's output buffer (the lag window's rest)
  wire::DecodedFrame decoded_;                   // reused input buffer
  v1::SessionSummary summary_;
};

}  // namespace mocap::server

#endif  // MOCAP_SERVER_SESSION_H_
