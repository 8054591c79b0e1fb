#include "server/session.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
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
  if (!config->resume_checkpoint.empty()) {
    absl::StatusOr<CheckpointState> state = DecodeCheckpointState(config->resume_checkpoint);
    if (!state.ok()) {
      return absl::Status(state.status().code(), absl::StrCat("SessionOpen.resume_checkpoint: ",
                                                              state.status().message()));
    }
    // Version 1 checkpoints carry no refiner state: resuming would not give
    // the results of an uninterrupted run, so say so instead.
    return absl::UnimplementedError(
        "SessionOpen.resume_checkpoint: this server cannot restore a session's refiner state "
        "yet; open a fresh session");
  }
  absl::StatusOr<pipeline::Refiner> refiner =
      pipeline::Refiner::Create(config->skeleton, config->options);
  if (!refiner.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("SessionOpen: ", refiner.status().message()));
  }
  refiner_.emplace(*std::move(refiner));
  joint_count_ = config->skeleton.joint_count();
  skeleton_name_ = config->skeleton.name();
  method_name_ = pipeline::MethodName({config->options.method, config->options.bone_lengths});
  checkpoint_interval_frames_ = config->checkpoint_interval_frames;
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
  absl::StatusOr<wire::DecodedFrame> decoded =
      wire::FrameFromProto(frame, joint_count_, options_.limits);
  if (!decoded.ok()) return decoded.status();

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

  refined_.clear();
  const absl::Time start = absl::Now();
  absl::Status pushed = refiner_->Push(frame.sequence(), decoded->frame, refined_);
  const int64_t processing_us = absl::ToInt64Microseconds(absl::Now() - start);
  if (!pushed.ok()) return pushed;
  last_sequence_ = frame.sequence();
  last_capture_time_us_ = frame.capture_time_us();
  pending_.push_back(std::move(pending));
  outcome = FrameOutcome::kRefined;
  EmitResults(refined_, processing_us, out);

  ++frames_since_checkpoint_;
  if (checkpoint_interval_frames_ > 0 && frames_since_checkpoint_ >= checkpoint_interval_frames_) {
    AppendCheckpoint(out);
  }
  return absl::OkStatus();
}

void Session::EmitResults(std::vector<pipeline::RefinedFrame>& refined, int64_t processing_us,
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

void Session::AppendCheckpoint(std::vector<v1::RefineResponse>& out) {
  if (!refiner_.has_value()) return;
  frames_since_checkpoint_ = 0;
  CheckpointState state;
  state.last_sequence = last_sequence_.value_or(0);
  state.frames_pushed = refiner_->frames_pushed();
  state.skeleton = skeleton_name_;
  state.method_name = method_name_;
  v1::Checkpoint* checkpoint = out.emplace_back().mutable_checkpoint();
  checkpoint->set_last_sequence(state.last_sequence);
  checkpoint->set_state(EncodeCheckpointState(state));
  summary_.set_checkpoints_sent(summary_.checkpoints_sent() + 1);
}

}  // namespace mocap::server
