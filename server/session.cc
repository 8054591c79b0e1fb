#include "server/session.h"

#include <limits>
#include <optional>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "proto/wire/status_conversion.h"
#include "server/checkpoint_state.h"

namespace mocap::server {

Session::Session(Options options) : options_(std::move(options)) {}

absl::Status Session::Handle(const v1::RefineRequest& request, int64_t queue_us,
                             std::vector<v1::RefineResponse>& out, FrameOutcome* outcome) {
  FrameOutcome frame_outcome = FrameOutcome::kRejected;
  absl::Status status;
  switch (request.kind_case()) {
    case v1::RefineRequest::kOpen:
      status = Open(request.open(), out);
      break;
    case v1::RefineRequest::kFrame:
      status = Refine(request.frame(), queue_us, out, frame_outcome);
      if (outcome != nullptr) *outcome = frame_outcome;
      break;
    case v1::RefineRequest::KIND_NOT_SET:
      status = absl::InvalidArgumentError("RefineRequest: neither open nor frame is set");
      break;
  }
  return status;
}

absl::Status Session::Open(const v1::SessionOpen& open, std::vector<v1::RefineResponse>& out) {
  if (refiner_.has_value()) {
    return absl::FailedPreconditionError("SessionOpen: the session is already open");
  }
  absl::StatusOr<wire::SessionConfig> config =
      wire::SessionConfigFromProto(open, options_.defaults);
  if (!config.ok()) return config.status();
  const std::string method_name =
      pipeline::MethodName({config->options.method, config->options.bone_lengths});
  std::optional<CheckpointState> resumed;
  absl::StatusOr<pipeline::Refiner> refiner = absl::UnknownError("unset");
  if (!config->resume_checkpoint.empty()) {
    // Never trusted: envelope, identity, the refiner's own checks, and every
    // session field must hold before anything of it is used.
    auto refuse = [](absl::string_view why) {
      return absl::InvalidArgumentError(absl::StrCat("SessionOpen.resume_checkpoint: ", why));
    };
    absl::StatusOr<CheckpointState> state =
        DecodeCheckpointState(config->resume_checkpoint, options_.checkpoint_key);
    if (!state.ok()) return refuse(state.status().message());
    if (state->skeleton != config->skeleton.name() || state->method_name != method_name) {
      return refuse(absl::StrCat(
          "made for skeleton '", wire::TruncateForEcho(state->skeleton, wire::kMaxEchoedNameBytes),
          "' and method '", wire::TruncateForEcho(state->method_name, wire::kMaxEchoedNameBytes),
          "', not '", config->skeleton.name(), "' and '", method_name, "'"));
    }
    refiner = pipeline::Refiner::Restore(config->skeleton, config->options, state->refiner_state);
    if (!refiner.ok()) return refuse(refiner.status().message());
    if (refiner->frames_pushed() != state->frames_pushed ||
        state->has_last_sequence != (state->frames_pushed > 0)) {
      return refuse("frame counts do not agree");
    }
    if (!summary_.ParseFromString(state->summary)) return refuse("malformed summary");
    // Invariants between the fields, whatever the key: the lag window holds
    // at most lag_frames + 1 inputs, in increasing sequence order, none after
    // the last one pushed (an entry that is never popped would grow the
    // session's memory and checkpoints without bound); counters agree.
    const size_t max_pending = static_cast<size_t>(refiner->lag_frames()) + 1;
    const uint64_t pushed = static_cast<uint64_t>(state->frames_pushed);
    if (state->pending.size() > max_pending || state->pending.size() > pushed ||
        summary_.frames_refined() > summary_.frames_received() ||
        summary_.duplicates_ignored() > summary_.frames_received() ||
        summary_.frames_refined() > pushed || pushed > summary_.frames_received()) {
      summary_.Clear();
      return refuse("inconsistent counters or lag-window inputs");
    }
    std::optional<uint64_t> previous;
    for (const PendingInput& input : state->pending) {
      Pending restored{input.sequence, 0, {}};
      if (!restored.problems.ParseFromString(input.problems) ||
          (state->has_last_sequence && input.sequence > state->last_sequence) ||
          !state->has_last_sequence || (previous.has_value() && input.sequence <= *previous)) {
        summary_.Clear();
        pending_.clear();
        return refuse("malformed pending inputs");
      }
      previous = input.sequence;
      pending_.push_back(std::move(restored));
    }
    resumed = *std::move(state);
  } else {
    refiner = pipeline::Refiner::Create(config->skeleton, config->options);
    if (!refiner.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("SessionOpen: ", refiner.status().message()));
    }
  }
  if (resumed.has_value()) {
    if (resumed->has_last_sequence) last_sequence_ = resumed->last_sequence;
    if (resumed->has_last_capture_time) last_capture_time_us_ = resumed->last_capture_time_us;
  }
  refiner_.emplace(*std::move(refiner));
  joint_count_ = config->skeleton.joint_count();
  skeleton_name_ = config->skeleton.name();
  method_name_ = method_name;
  checkpoint_interval_frames_ = config->checkpoint_interval_frames;
  // Checkpoints that could not be sent would end the session at its first
  // one, drain checkpoints too (no failover): refuse such a set-up now.
  const int64_t checkpoint_bytes = WorstCaseCheckpointBytes();
  absl::Status fits = absl::OkStatus();
  if (options_.max_checkpoint_bytes > 0 && checkpoint_bytes > options_.max_checkpoint_bytes) {
    fits = absl::InvalidArgumentError(absl::StrCat(
        "SessionOpen: skeleton '", skeleton_name_, "' with lag_ms ", config->options.lag_ms,
        " at nominal_rate_hz ", config->options.nominal_rate_hz, " makes checkpoints of up to ",
        checkpoint_bytes, " bytes, more than the server's checkpoint limit of ",
        options_.max_checkpoint_bytes,
        " bytes (--max_checkpoint_bytes, capped at --max_message_bytes): ask for a shorter lag_ms "
        "or a lower nominal_rate_hz"));
  } else if (options_.max_checkpoint_bytes_per_frame > 0 && checkpoint_interval_frames_ > 0 &&
             checkpoint_bytes > options_.max_checkpoint_bytes_per_frame *
                                    static_cast<int64_t>(checkpoint_interval_frames_)) {
    const int64_t minimum = (checkpoint_bytes + options_.max_checkpoint_bytes_per_frame - 1) /
                            options_.max_checkpoint_bytes_per_frame;
    fits = absl::InvalidArgumentError(
        absl::StrCat("SessionOpen.checkpoint_interval_frames: ", checkpoint_interval_frames_,
                     " frames with checkpoints of up to ", checkpoint_bytes,
                     " bytes is more than the server's ", options_.max_checkpoint_bytes_per_frame,
                     " checkpoint bytes per frame (--max_checkpoint_bytes_per_frame); at least ",
                     minimum, " frames"));
  }
  if (fits.ok() && options_.memory_budget != nullptr) {
    absl::StatusOr<SessionMemoryBudget::Reservation> reserved = options_.memory_budget->Reserve(
        SessionCharge(checkpoint_bytes, options_.inbox_bytes, options_.outbox_bytes,
                      options_.http2_stream_window_bytes));
    if (reserved.ok()) {
      memory_ = *std::move(reserved);
    } else {
      fits = absl::ResourceExhaustedError(
          absl::StrCat("SessionOpen: skeleton '", skeleton_name_, "' with lag_ms ",
                       config->options.lag_ms, " at nominal_rate_hz ",
                       config->options.nominal_rate_hz, ": ", reserved.status().message()));
    }
  }
  if (!fits.ok()) {
    refiner_.reset();
    summary_.Clear();
    pending_.clear();
    last_sequence_.reset();
    last_capture_time_us_.reset();
    return fits;
  }
  cheap_ = pipeline::SpecOf(config->options.method).cost == pipeline::CostClass::kCheap &&
           refiner_->lag_frames() <= kMaxInlineLagFrames;
  nominal_rate_hz_ = config->options.nominal_rate_hz;
  *out.emplace_back().mutable_opened() =
      wire::DescribeSession(*config, options_.session_id, options_.inbox_capacity);
  return absl::OkStatus();
}

absl::Status Session::Refine(const v1::Frame& frame, int64_t queue_us,
                             std::vector<v1::RefineResponse>& out, FrameOutcome& outcome) {
  outcome = FrameOutcome::kRejected;
  if (!refiner_.has_value()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "frame ", frame.sequence(), ": sent before SessionOpen; open the session first"));
  }
  summary_.set_frames_received(summary_.frames_received() + 1);
  if (last_sequence_.has_value() && frame.sequence() <= *last_sequence_) {
    summary_.set_duplicates_ignored(summary_.duplicates_ignored() + 1);
    outcome = FrameOutcome::kDuplicate;
    return absl::OkStatus();
  }
  wire::DecodedFrame* const decoded = &decoded_;  // reused: no allocation per frame
  if (absl::Status valid = wire::FrameFromProto(frame, joint_count_, options_.limits, decoded);
      !valid.ok()) {
    return valid;
  }

  Pending pending{frame.sequence(), queue_us, decoded->problems};
  if (last_capture_time_us_.has_value() && frame.capture_time_us() <= *last_capture_time_us_) {
    pending.problems.set_time_not_increasing(true);
  }
  const v1::InputProblems& problems = pending.problems;
  if (problems.nonfinite_joints() > 0 || problems.absurd_joints() > 0 ||
      problems.zero_confidence_joints() > 0 || problems.confidence_out_of_range() > 0 ||
      problems.time_not_increasing()) {
    summary_.set_frames_with_input_problems(summary_.frames_with_input_problems() + 1);
  }
  summary_.set_missing_joint_frames(summary_.missing_joint_frames() + decoded->missing_joints);

  const absl::Time start = absl::Now();
  const absl::StatusOr<bool> ready =
      refiner_->Push(frame.sequence(), decoded->frame, refined_frame_);
  const int64_t processing_us = absl::ToInt64Microseconds(absl::Now() - start);
  if (!ready.ok()) return ready.status();
  last_sequence_ = frame.sequence();
  last_capture_time_us_ = frame.capture_time_us();
  pending_.push_back(std::move(pending));
  outcome = FrameOutcome::kRefined;
  if (*ready) EmitResults(absl::MakeConstSpan(&refined_frame_, 1), processing_us, out);

  ++frames_since_checkpoint_;
  if (checkpoint_interval_frames_ > 0 && frames_since_checkpoint_ >= checkpoint_interval_frames_) {
    AppendCheckpoint(out);
  }
  return absl::OkStatus();
}

void Session::EmitResults(absl::Span<const pipeline::RefinedFrame> refined, int64_t processing_us,
                          std::vector<v1::RefineResponse>& out) {
  for (const pipeline::RefinedFrame& frame : refined) {
    v1::RefinedFrame* result = out.emplace_back().mutable_result();
    wire::RefinedFrameToProto(frame, result);
    // Results come out in input order; inputs before this one produced none.
    while (!pending_.empty() && pending_.front().sequence < frame.sequence) pending_.pop_front();
    if (!pending_.empty() && pending_.front().sequence == frame.sequence) {
      *result->mutable_input() = pending_.front().problems;
      result->mutable_timing()->set_queue_us(pending_.front().queue_us);
      pending_.pop_front();
    }
    result->mutable_timing()->set_processing_us(processing_us);
    summary_.set_frames_refined(summary_.frames_refined() + 1);
  }
}

void Session::End(std::vector<v1::RefineResponse>& out) {
  if (refiner_.has_value()) {
    refined_.clear();
    const absl::Time start = absl::Now();
    refiner_->Flush(refined_);
    EmitResults(refined_, absl::ToInt64Microseconds(absl::Now() - start), out);
  }
  *out.emplace_back().mutable_summary() = summary_;
}

int64_t Session::WorstCaseCheckpointBytes() const {
  if (!refiner_.has_value()) return 0;
  CheckpointState state = MakeCheckpointState();
  v1::SessionSummary summary;
  constexpr uint64_t kMax64 = std::numeric_limits<uint64_t>::max();
  summary.set_frames_received(kMax64);
  summary.set_frames_refined(kMax64);
  summary.set_duplicates_ignored(kMax64);
  summary.set_frames_with_input_problems(kMax64);
  summary.set_missing_joint_frames(kMax64);
  summary.set_checkpoints_sent(kMax64);
  state.summary = summary.SerializeAsString();
  v1::InputProblems problems;
  constexpr uint32_t kMax32 = std::numeric_limits<uint32_t>::max();
  problems.set_nonfinite_joints(kMax32);
  problems.set_absurd_joints(kMax32);
  problems.set_zero_confidence_joints(kMax32);
  problems.set_confidence_out_of_range(kMax32);
  problems.set_time_not_increasing(true);
  // The lag window holds lag_frames results back; the newest input is pending too.
  state.pending.assign(static_cast<size_t>(refiner_->lag_frames()) + 1,
                       PendingInput{kMax64, problems.SerializeAsString()});
  state.last_sequence = kMax64;
  // The envelope's message writes integers as varints and leaves out false
  // bools: the longest forms are the largest count, a negative time and set flags.
  state.frames_pushed = std::numeric_limits<int64_t>::max();
  state.last_capture_time_us = std::numeric_limits<int64_t>::min();
  state.has_last_sequence = true;
  state.has_last_capture_time = true;
  v1::RefineResponse response;
  v1::Checkpoint* checkpoint = response.mutable_checkpoint();
  checkpoint->set_last_sequence(state.last_sequence);
  checkpoint->set_state(EncodeCheckpointState(state, options_.checkpoint_key));
  return static_cast<int64_t>(response.ByteSizeLong());
}

CheckpointState Session::MakeCheckpointState() const {
  CheckpointState state;
  state.last_sequence = last_sequence_.value_or(0);
  state.frames_pushed = refiner_->frames_pushed();
  state.skeleton = skeleton_name_;
  state.method_name = method_name_;
  state.refiner_state = refiner_->SerializeState();
  state.has_last_sequence = last_sequence_.has_value();
  state.has_last_capture_time = last_capture_time_us_.has_value();
  state.last_capture_time_us = last_capture_time_us_.value_or(0);
  state.summary = summary_.SerializeAsString();
  for (const Pending& input : pending_) {
    state.pending.push_back({input.sequence, input.problems.SerializeAsString()});
  }
  return state;
}

void Session::AppendCheckpoint(std::vector<v1::RefineResponse>& out) {
  if (!refiner_.has_value()) return;
  frames_since_checkpoint_ = 0;
  // Counted before the snapshot, so a resumed session's summary includes it.
  summary_.set_checkpoints_sent(summary_.checkpoints_sent() + 1);
  CheckpointState state = MakeCheckpointState();
  v1::Checkpoint* checkpoint = out.emplace_back().mutable_checkpoint();
  checkpoint->set_last_sequence(state.last_sequence);
  checkpoint->set_state(EncodeCheckpointState(state, options_.checkpoint_key));
}

}  // namespace mocap::server
