#include "proto/wire/frame_conversion.h"

#include <cmath>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace mocap::wire {

absl::StatusOr<DecodedFrame> FrameFromProto(const v1::Frame& frame, int joint_count,
                                            const FrameLimits& limits) {
  DecodedFrame decoded;
  if (absl::Status status = FrameFromProto(frame, joint_count, limits, &decoded); !status.ok()) {
    return status;
  }
  return decoded;
}

absl::Status FrameFromProto(const v1::Frame& frame, int joint_count, const FrameLimits& limits,
                            DecodedFrame* decoded_out) {
  if (frame.positions_m_size() != 3 * joint_count) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame ", frame.sequence(), ": positions_m has ", frame.positions_m_size(),
                     " values, the skeleton needs 3 x ", joint_count, " = ", 3 * joint_count));
  }
  if (frame.confidence_size() != 0 && frame.confidence_size() != joint_count) {
    return absl::InvalidArgumentError(absl::StrCat("frame ", frame.sequence(), ": confidence has ",
                                                   frame.confidence_size(),
                                                   " values, expected 0 (all 1) or ", joint_count));
  }
  DecodedFrame& decoded = *decoded_out;
  decoded.problems.Clear();
  decoded.missing_joints = 0;
  motion::Frame& out = decoded.frame;
  out.capture_time_us = frame.capture_time_us();
  out.positions_m.resize(3, joint_count);
  out.confidence.resize(joint_count);
  v1::InputProblems& problems = decoded.problems;
  for (int j = 0; j < joint_count; ++j) {
    double confidence = 1.0;
    if (frame.confidence_size() > 0) {
      confidence = frame.confidence(j);
      if (std::isnan(confidence) || confidence < 0.0) {
        problems.set_confidence_out_of_range(problems.confidence_out_of_range() + 1);
        confidence = 0.0;
      } else if (confidence > 1.0) {
        problems.set_confidence_out_of_range(problems.confidence_out_of_range() + 1);
        confidence = 1.0;
      } else if (confidence == 0.0) {
        problems.set_zero_confidence_joints(problems.zero_confidence_joints() + 1);
      }
    }
    bool finite = true;
    bool absurd = false;
    for (int axis = 0; axis < 3; ++axis) {
      const double value = frame.positions_m(3 * j + axis);
      out.positions_m(axis, j) = value;
      if (!std::isfinite(value)) {
        finite = false;
      } else if (std::abs(value) > limits.max_abs_coordinate_m) {
        absurd = true;
      }
    }
    if (!finite) {
      problems.set_nonfinite_joints(problems.nonfinite_joints() + 1);
      out.positions_m.col(j).setZero();
      confidence = 0.0;
    } else if (absurd) {
      problems.set_absurd_joints(problems.absurd_joints() + 1);
      out.positions_m.col(j).setZero();
      confidence = 0.0;
    }
    out.confidence[j] = confidence;
    if (confidence == 0.0) ++decoded.missing_joints;
  }
  return absl::OkStatus();
}

v1::Frame FrameToProto(uint64_t sequence, const motion::Frame& frame) {
  v1::Frame out;
  FrameToProto(sequence, frame, &out);
  return out;
}

void FrameToProto(uint64_t sequence, const motion::Frame& frame, v1::Frame* out) {
  out->Clear();  // keeps the repeated fields' capacity
  out->set_sequence(sequence);
  out->set_capture_time_us(frame.capture_time_us);
  const int joint_count = frame.joint_count();
  out->mutable_positions_m()->Reserve(3 * joint_count);
  for (int j = 0; j < joint_count; ++j) {
    for (int axis = 0; axis < 3; ++axis) {
      out->add_positions_m(static_cast<float>(frame.positions_m(axis, j)));
    }
  }
  const bool all_one = frame.confidence.size() == 0 || (frame.confidence.array() == 1.0).all();
  if (!all_one) {
    out->mutable_confidence()->Reserve(static_cast<int>(frame.confidence.size()));
    for (Eigen::Index j = 0; j < frame.confidence.size(); ++j) {
      out->add_confidence(static_cast<float>(frame.confidence[j]));
    }
  }
}

void RefinedFrameToProto(const pipeline::RefinedFrame& refined, v1::RefinedFrame* out) {
  out->set_sequence(refined.sequence);
  out->set_capture_time_us(refined.capture_time_us);
  const Eigen::Index joint_count = refined.positions_m.cols();
  out->mutable_positions_m()->Reserve(static_cast<int>(3 * joint_count));
  for (Eigen::Index j = 0; j < joint_count; ++j) {
    for (int axis = 0; axis < 3; ++axis) {
      out->add_positions_m(static_cast<float>(refined.positions_m(axis, j)));
    }
  }
  for (Eigen::Index j = 0; j < refined.position_sigma_m.size(); ++j) {
    out->add_position_sigma_m(static_cast<float>(refined.position_sigma_m[j]));
  }
  for (Eigen::Index m = 0; m < refined.bone_lengths_m.size(); ++m) {
    out->add_bone_lengths_m(static_cast<float>(refined.bone_lengths_m[m]));
  }
  for (Eigen::Index a = 0; a < refined.angles_deg.size(); ++a) {
    out->add_angles_deg(static_cast<float>(refined.angles_deg[a]));
  }
  for (const bool observed : refined.joint_observed) out->add_joint_observed(observed);
  v1::RefinerReport* report = out->mutable_report();
  report->set_missing_joints(static_cast<uint32_t>(refined.report.missing_joints));
  report->set_coasting_joints(static_cast<uint32_t>(refined.report.coasting_joints));
  report->set_censored_axes(static_cast<uint32_t>(refined.report.censored_axes));
  report->set_optimiser_generations(static_cast<uint32_t>(refined.report.optimiser_generations));
  report->set_optimiser_evaluations(static_cast<uint32_t>(refined.report.optimiser_evaluations));
  report->set_bone_error_m(refined.report.bone_error_m);
}

pipeline::RefinedFrame RefinedFrameFromProto(const v1::RefinedFrame& refined) {
  pipeline::RefinedFrame out;
  out.sequence = refined.sequence();
  out.capture_time_us = refined.capture_time_us();
  const int joint_count = refined.positions_m_size() / 3;
  out.positions_m.resize(3, joint_count);
  for (int j = 0; j < joint_count; ++j) {
    for (int axis = 0; axis < 3; ++axis) {
      out.positions_m(axis, j) = refined.positions_m(3 * j + axis);
    }
  }
  out.position_sigma_m.resize(refined.position_sigma_m_size());
  for (int j = 0; j < refined.position_sigma_m_size(); ++j) {
    out.position_sigma_m[j] = refined.position_sigma_m(j);
  }
  out.bone_lengths_m.resize(refined.bone_lengths_m_size());
  for (int m = 0; m < refined.bone_lengths_m_size(); ++m) {
    out.bone_lengths_m[m] = refined.bone_lengths_m(m);
  }
  out.angles_deg.resize(refined.angles_deg_size());
  for (int a = 0; a < refined.angles_deg_size(); ++a) out.angles_deg[a] = refined.angles_deg(a);
  out.joint_observed.assign(refined.joint_observed().begin(), refined.joint_observed().end());
  const v1::RefinerReport& report = refined.report();
  out.report.missing_joints = static_cast<int>(report.missing_joints());
  out.report.coasting_joints = static_cast<int>(report.coasting_joints());
  out.report.censored_axes = static_cast<int>(report.censored_axes());
  out.report.optimiser_generations = static_cast<int>(report.optimiser_generations());
  out.report.optimiser_evaluations = static_cast<int>(report.optimiser_evaluations());
  out.report.bone_error_m = report.bone_error_m();
  return out;
}

}  // namespace mocap::wire
