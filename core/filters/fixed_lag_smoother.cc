#include "core/filters/fixed_lag_smoother.h"

#include <limits>

#include "absl/strings/str_cat.h"
#include "core/filters/rts_smoother.h"

namespace mocap::filters {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Runs the RTS recursion of one joint axis backwards over the whole window,
// newest to oldest, calling visit(age, smoothed, initialized) with age = 0 for
// the newest frame. Allocates nothing.
template <typename Visit>
void SmoothBackwards(const FixedLagState& state, int joint_count, int joint, int axis,
                     Visit&& visit) {
  const int slots = static_cast<int>(state.capture_time_us.size());
  auto at = [&](int slot) -> const AxisState& {
    return state.filtered[(static_cast<size_t>(slot) * joint_count + joint) * 3 + axis];
  };
  auto flag = [&](const std::vector<char>& flags, int slot) {
    return flags[static_cast<size_t>(slot) * joint_count + joint] != 0;
  };
  int slot = state.newest;
  bool initialized = flag(state.initialized, slot);
  AxisState smoothed = at(slot);
  visit(0, smoothed, initialized);
  for (int age = 1; age < state.count; ++age) {
    const int next = slot;
    slot = (slot - 1 + slots) % slots;
    initialized = flag(state.initialized, slot);
    if (!initialized) {
      smoothed = at(slot);
    } else if (flag(state.restarted, next)) {
      smoothed = at(slot);  // no link across a (re)initialisation
    } else {
      smoothed =
          RtsBackwardStep(at(slot), smoothed, state.transitions[next], state.process_noises[next]);
    }
    visit(age, smoothed, initialized);
  }
}

}  // namespace

Eigen::Vector3d FixedLagState::position_m(int joint) const {
  if (!output_initialized[joint]) return Eigen::Vector3d::Constant(kNaN);
  const size_t b = static_cast<size_t>(joint) * 3;
  return Eigen::Vector3d(output[b].x[0], output[b + 1].x[0], output[b + 2].x[0]);
}

Eigen::Vector3d FixedLagState::velocity_mps(int joint) const {
  if (!output_initialized[joint]) return Eigen::Vector3d::Constant(kNaN);
  const size_t b = static_cast<size_t>(joint) * 3;
  return Eigen::Vector3d(output[b].x[1], output[b + 1].x[1], output[b + 2].x[1]);
}

Eigen::Matrix3d FixedLagState::position_covariance_m2(int joint) const {
  const size_t b = static_cast<size_t>(joint) * 3;
  return Eigen::Vector3d(output[b].P(0, 0), output[b + 1].P(0, 0), output[b + 2].P(0, 0))
      .asDiagonal();
}

absl::Status FixedLagSmoother::Options::Validate() const {
  if (lag_frames < 0) {
    return absl::InvalidArgumentError(absl::StrCat("lag_frames must be ≥ 0, got ", lag_frames));
  }
  return absl::OkStatus();
}

absl::StatusOr<FixedLagSmoother> FixedLagSmoother::Create(int joint_count, const Options& options) {
  if (joint_count < 1) {
    return absl::InvalidArgumentError(absl::StrCat("joint_count must be ≥ 1, got ", joint_count));
  }
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  return FixedLagSmoother(joint_count, options);
}

FixedLagState FixedLagSmoother::InitialState() const {
  const size_t slots = static_cast<size_t>(options_.lag_frames) + 1;
  const size_t joints = static_cast<size_t>(joint_count_);
  FixedLagState state;
  state.filtered.resize(slots * joints * 3);
  state.transitions.assign(slots, Eigen::Matrix2d::Identity());
  state.process_noises.assign(slots, Eigen::Matrix2d::Zero());
  state.initialized.assign(slots * joints, 0);
  state.restarted.assign(slots * joints, 0);
  state.capture_time_us.assign(slots, 0);
  state.output.resize(joints * 3);
  state.output_initialized.assign(joints, 0);
  return state;
}

absl::Status FixedLagSmoother::Push(const BankState& bank_state, FixedLagState& state) const {
  const int slots = options_.lag_frames + 1;
  if (static_cast<int>(bank_state.joints.size()) != joint_count_ ||
      static_cast<int>(state.capture_time_us.size()) != slots ||
      state.filtered.size() != static_cast<size_t>(slots) * joint_count_ * 3 ||
      static_cast<int>(state.output_initialized.size()) != joint_count_) {
    return absl::FailedPreconditionError(
        "fixed-lag state or bank state does not match the smoother");
  }
  // Append the newest frame.
  const int slot = (state.newest + 1) % slots;
  state.newest = slot;
  if (state.count < slots) ++state.count;
  ++state.frames_pushed;
  state.transitions[slot] = bank_state.last_transition;
  state.process_noises[slot] = bank_state.last_process_noise;
  state.capture_time_us[slot] = bank_state.previous_capture_time_us;
  for (int j = 0; j < joint_count_; ++j) {
    const JointState& joint = bank_state.joints[j];
    const size_t flag = static_cast<size_t>(slot) * joint_count_ + j;
    state.initialized[flag] = joint.initialized;
    state.restarted[flag] = joint.restarted;
    for (int i = 0; i < 3; ++i) state.filtered[flag * 3 + i] = joint.axes[i];
  }
  state.has_output = state.count == slots;
  if (!state.has_output) return absl::OkStatus();

  // x_{k−L|k}: the oldest slot after the backward pass.
  const int oldest_age = slots - 1;
  state.output_frame_index = state.frames_pushed - slots;
  state.output_capture_time_us = state.capture_time_us[(slot + 1) % slots];
  for (int j = 0; j < joint_count_; ++j) {
    for (int i = 0; i < 3; ++i) {
      SmoothBackwards(state, joint_count_, j, i,
                      [&](int age, const AxisState& smoothed, bool initialized) {
                        if (age != oldest_age) return;
                        state.output[static_cast<size_t>(j) * 3 + i] = smoothed;
                        state.output_initialized[j] = initialized;
                      });
    }
  }
  return absl::OkStatus();
}

std::vector<motion::Positions> FixedLagSmoother::SmoothWindow(const FixedLagState& state) const {
  std::vector<motion::Positions> window(state.count,
                                        motion::Positions::Constant(3, joint_count_, kNaN));
  if (state.count == 0) return window;
  for (int j = 0; j < joint_count_; ++j) {
    for (int i = 0; i < 3; ++i) {
      SmoothBackwards(state, joint_count_, j, i,
                      [&](int age, const AxisState& smoothed, bool initialized) {
                        if (initialized) window[state.count - 1 - age](i, j) = smoothed.x[0];
                      });
    }
  }
  return window;
}

}  // namespace mocap::filters
