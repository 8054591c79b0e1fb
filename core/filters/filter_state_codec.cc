#include "core/filters/filter_state_codec.h"

#include <cstdint>
#include <limits>
#include <vector>

namespace mocap::filters {
namespace {

using base::ByteReader;
using base::ByteWriter;

// x, then P row by row (no count: always 2 + 4 doubles).
void EncodeAxis(const AxisState& axis, ByteWriter& out) {
  out.F64(axis.x[0]);
  out.F64(axis.x[1]);
  out.F64(axis.P(0, 0));
  out.F64(axis.P(0, 1));
  out.F64(axis.P(1, 0));
  out.F64(axis.P(1, 1));
}

void DecodeAxis(ByteReader& in, AxisState& axis) {
  axis.x[0] = in.F64();
  axis.x[1] = in.F64();
  axis.P(0, 0) = in.F64();
  axis.P(0, 1) = in.F64();
  axis.P(1, 0) = in.F64();
  axis.P(1, 1) = in.F64();
}

void EncodeAxes(const std::vector<AxisState>& axes, ByteWriter& out) {
  out.Count(axes.size());
  for (const AxisState& axis : axes) EncodeAxis(axis, out);
}

void DecodeAxes(ByteReader& in, std::vector<AxisState>& axes) {
  if (!in.Count(axes.size())) return;
  for (AxisState& axis : axes) DecodeAxis(in, axis);
}

void EncodeMatrices2(const std::vector<Eigen::Matrix2d>& matrices, ByteWriter& out) {
  out.Count(matrices.size());
  for (const Eigen::Matrix2d& m : matrices) out.Dense(m);
}

void DecodeMatrices2(ByteReader& in, std::vector<Eigen::Matrix2d>& matrices) {
  if (!in.Count(matrices.size())) return;
  for (Eigen::Matrix2d& m : matrices) in.Dense(m);
}

void EncodeFlags(const std::vector<char>& flags, ByteWriter& out) {
  out.Count(flags.size());
  for (char flag : flags) out.Bool(flag != 0);
}

void DecodeFlags(ByteReader& in, std::vector<char>& flags) {
  if (!in.Count(flags.size())) return;
  for (char& flag : flags) flag = in.Bool() ? 1 : 0;
}

void EncodeCounters(const JointCounters& counters, ByteWriter& out) {
  out.I64(counters.missing);
  out.I64(counters.coasting);
  out.I64(counters.reinitialised);
  out.I64(counters.censored);
}

void DecodeCounters(ByteReader& in, JointCounters& counters) {
  counters.missing = in.I64();
  counters.coasting = in.I64();
  counters.reinitialised = in.I64();
  counters.censored = in.I64();
}

}  // namespace

void Encode(const BankState& state, ByteWriter& out) {
  out.Count(state.joints.size());
  for (const JointState& joint : state.joints) {
    out.Bool(joint.initialized);
    out.Bool(joint.restarted);
    for (const AxisState& axis : joint.axes) EncodeAxis(axis, out);
    out.Dense(joint.band_lower_m);
    out.Dense(joint.band_upper_m);
    out.I32(joint.velocity_window_count);
    out.I32(joint.velocity_window_next);
    out.I32(joint.consecutive_coasting_frames);
    EncodeCounters(joint.counters, out);
  }
  out.Count(state.velocity_window_mps.size());
  for (const Eigen::Vector3d& v : state.velocity_window_mps) out.Dense(v);
  out.Bool(state.has_previous_frame);
  out.I64(state.previous_capture_time_us);
  out.I64(state.frame_count);
  out.F64(state.last_dt_s);
  out.Dense(state.last_transition);
  out.Dense(state.last_process_noise);
}

bool Decode(ByteReader& in, BankState& state) {
  if (!in.Count(state.joints.size())) return false;
  const size_t joints = state.joints.size();
  // N, the ring length per joint (InitialState makes J·N slots).
  const int window = joints == 0 ? 0 : static_cast<int>(state.velocity_window_mps.size() / joints);
  for (JointState& joint : state.joints) {
    joint.initialized = in.Bool();
    joint.restarted = in.Bool();
    for (AxisState& axis : joint.axes) DecodeAxis(in, axis);
    in.Dense(joint.band_lower_m);
    in.Dense(joint.band_upper_m);
    joint.velocity_window_count = in.Int(0, window);
    joint.velocity_window_next = in.Int(0, window > 0 ? window - 1 : 0);
    joint.consecutive_coasting_frames = in.Int(0, std::numeric_limits<int32_t>::max());
    DecodeCounters(in, joint.counters);
  }
  if (!in.Count(state.velocity_window_mps.size())) return false;
  for (Eigen::Vector3d& v : state.velocity_window_mps) in.Dense(v);
  state.has_previous_frame = in.Bool();
  state.previous_capture_time_us = in.I64();
  state.frame_count = in.I64();
  if (state.frame_count < 0) in.Fail();
  state.last_dt_s = in.F64();
  in.Dense(state.last_transition);
  in.Dense(state.last_process_noise);
  return in.ok();
}

void Encode(const FixedLagState& state, ByteWriter& out) {
  EncodeAxes(state.filtered, out);
  EncodeMatrices2(state.transitions, out);
  EncodeMatrices2(state.process_noises, out);
  EncodeFlags(state.initialized, out);
  EncodeFlags(state.restarted, out);
  out.Count(state.capture_time_us.size());
  for (int64_t time_us : state.capture_time_us) out.I64(time_us);
  out.I32(state.count);
  out.I32(state.newest);
  out.I64(state.frames_pushed);
  out.Bool(state.has_output);
  out.I64(state.output_frame_index);
  out.I64(state.output_capture_time_us);
  EncodeAxes(state.output, out);
  EncodeFlags(state.output_initialized, out);
}

bool Decode(ByteReader& in, FixedLagState& state) {
  DecodeAxes(in, state.filtered);
  DecodeMatrices2(in, state.transitions);
  DecodeMatrices2(in, state.process_noises);
  DecodeFlags(in, state.initialized);
  DecodeFlags(in, state.restarted);
  if (in.Count(state.capture_time_us.size())) {
    for (int64_t& time_us : state.capture_time_us) time_us = in.I64();
  }
  // L + 1 slots.
  const int slots = static_cast<int>(state.capture_time_us.size());
  state.count = in.Int(0, slots);
  state.newest = in.Int(-1, slots - 1);
  state.frames_pushed = in.I64();
  state.has_output = in.Bool();
  state.output_frame_index = in.I64();
  state.output_capture_time_us = in.I64();
  if (state.frames_pushed < 0 || state.output_frame_index < 0 ||
      state.count > state.frames_pushed || (state.count > 0) != (state.newest >= 0)) {
    in.Fail();
  }
  DecodeAxes(in, state.output);
  DecodeFlags(in, state.output_initialized);
  return in.ok();
}

void Encode(const OneEuroFilter::State& state, ByteWriter& out) {
  out.Bool(state.initialized);
  out.F64(state.value);
  out.F64(state.derivative);
  out.I64(state.time_us);
}

bool Decode(ByteReader& in, OneEuroFilter::State& state) {
  state.initialized = in.Bool();
  state.value = in.F64();
  state.derivative = in.F64();
  state.time_us = in.I64();
  return in.ok();
}

void Encode(const NoiseEstimate& estimate, ByteWriter& out) {
  out.Dense(estimate.variance_m2);
  out.Dense(estimate.recent_m);
  out.Dense(estimate.recent_dt_s);
  out.I32(estimate.recent_count);
  out.I64(estimate.samples);
}

bool Decode(ByteReader& in, NoiseEstimate& estimate) {
  in.Dense(estimate.variance_m2);
  in.Dense(estimate.recent_m);
  in.Dense(estimate.recent_dt_s);
  estimate.recent_count = in.Int(0, 3);
  estimate.samples = in.I64();
  if (estimate.samples < 0) in.Fail();
  return in.ok();
}

}  // namespace mocap::filters
