#include "core/filters/rts_smoother.h"

#include <limits>

#include "Eigen/Cholesky"

namespace mocap::filters {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

motion::Recording EmptyLike(const motion::Recording& recording, const char* suffix) {
  motion::Recording out;
  out.skeleton = recording.skeleton;
  out.nominal_rate_hz = recording.nominal_rate_hz;
  out.source = recording.source + suffix;
  out.frames.reserve(recording.frames.size());
  return out;
}

motion::Frame OutputFrame(int64_t capture_time_us, int joint_count) {
  motion::Frame frame;
  frame.capture_time_us = capture_time_us;
  frame.positions_m = motion::Positions::Constant(3, joint_count, kNaN);
  frame.confidence = Eigen::VectorXd::Zero(joint_count);
  return frame;
}

}  // namespace

AxisState RtsBackwardStep(const AxisState& filtered, const AxisState& smoothed_next,
                          const Eigen::Matrix2d& F_next, const Eigen::Matrix2d& Q_next) {
  // (RTS1) P_{k+1|k} = F P_{k|k} Fᵀ + Q
  const Eigen::Matrix2d predicted_P = F_next * filtered.P * F_next.transpose() + Q_next;
  // (RTS2) C = P_{k|k} Fᵀ P_{k+1|k}⁻¹  ⇔  P_{k+1|k} Cᵀ = F P_{k|k}
  const Eigen::Matrix2d C = predicted_P.llt().solve(F_next * filtered.P).transpose();
  AxisState smoothed;
  // (RTS3) x_{k|N} = x_{k|k} + C (x_{k+1|N} − F x_{k|k})
  smoothed.x = filtered.x + C * (smoothed_next.x - F_next * filtered.x);
  // (RTS4) P_{k|N} = P_{k|k} + C (P_{k+1|N} − P_{k+1|k}) Cᵀ
  smoothed.P = filtered.P + C * (smoothed_next.P - predicted_P) * C.transpose();
  smoothed.P(0, 1) = smoothed.P(1, 0) = 0.5 * (smoothed.P(0, 1) + smoothed.P(1, 0));
  return smoothed;
}

std::vector<AxisState> RtsSmoothAxis(const std::vector<AxisFilterStep>& history) {
  std::vector<AxisState> smoothed(history.size());
  if (history.empty()) return smoothed;
  smoothed.back() = history.back().filtered;
  for (size_t k = history.size() - 1; k-- > 0;) {
    const AxisFilterStep& next = history[k + 1];
    smoothed[k] = next.restart ? history[k].filtered
                               : RtsBackwardStep(history[k].filtered, smoothed[k + 1],
                                                 next.transition, next.process_noise);
  }
  return smoothed;
}

absl::StatusOr<motion::Recording> FilterRecording(const FilterBank& bank,
                                                  const motion::Recording& recording) {
  motion::Recording out = EmptyLike(recording, " | filtered");
  BankState state = bank.InitialState();
  for (const motion::Frame& frame : recording.frames) {
    if (absl::Status s = bank.Step(frame, state); !s.ok()) return s;
    motion::Frame result = OutputFrame(frame.capture_time_us, bank.joint_count());
    for (int j = 0; j < bank.joint_count(); ++j) {
      if (!state.joints[j].initialized) continue;
      result.positions_m.col(j) = state.joints[j].position_m();
      result.confidence[j] = 1.0;
    }
    out.frames.push_back(std::move(result));
  }
  return out;
}

absl::StatusOr<motion::Recording> RtsSmoothRecording(const FilterBank& bank,
                                                     const motion::Recording& recording) {
  const int joint_count = bank.joint_count();
  const size_t frame_count = recording.frames.size();
  // History of every frame, joint and axis: filtered state and the flags;
  // F, Q once per frame (shared by every joint and axis).
  std::vector<AxisState> filtered(frame_count * joint_count * 3);
  std::vector<char> initialized(frame_count * joint_count, 0);
  std::vector<char> restarted(frame_count * joint_count, 0);
  std::vector<Eigen::Matrix2d> transitions(frame_count);
  std::vector<Eigen::Matrix2d> process_noises(frame_count);
  BankState state = bank.InitialState();
  for (size_t k = 0; k < frame_count; ++k) {
    if (absl::Status s = bank.Step(recording.frames[k], state); !s.ok()) return s;
    transitions[k] = state.last_transition;
    process_noises[k] = state.last_process_noise;
    for (int j = 0; j < joint_count; ++j) {
      const JointState& joint = state.joints[j];
      initialized[k * joint_count + j] = joint.initialized;
      restarted[k * joint_count + j] = joint.restarted;
      for (int i = 0; i < 3; ++i) filtered[(k * joint_count + j) * 3 + i] = joint.axes[i];
    }
  }

  motion::Recording out = EmptyLike(recording, " | rts");
  for (size_t k = 0; k < frame_count; ++k) {
    out.frames.push_back(OutputFrame(recording.frames[k].capture_time_us, joint_count));
  }
  std::vector<AxisFilterStep> history;
  history.reserve(frame_count);
  for (int j = 0; j < joint_count; ++j) {
    // A joint stays initialised once it is: smooth from its first frame on.
    size_t first = 0;
    while (first < frame_count && !initialized[first * joint_count + j]) ++first;
    if (first == frame_count) continue;
    for (int i = 0; i < 3; ++i) {
      history.clear();
      for (size_t k = first; k < frame_count; ++k) {
        AxisFilterStep step;
        step.filtered = filtered[(k * joint_count + j) * 3 + i];
        step.transition = transitions[k];
        step.process_noise = process_noises[k];
        step.restart = restarted[k * joint_count + j] != 0;
        history.push_back(step);
      }
      const std::vector<AxisState> smoothed = RtsSmoothAxis(history);
      for (size_t k = first; k < frame_count; ++k) {
        out.frames[k].positions_m(i, j) = smoothed[k - first].x[0];
        out.frames[k].confidence[j] = 1.0;
      }
    }
  }
  return out;
}

}  // namespace mocap::filters
