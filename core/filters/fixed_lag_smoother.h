// FixedLagSmoother: streaming RTS over the last L frames of a FilterBank
// (algorithms.md §4.3, "streaming"): after frame k it outputs x_{k−L|k}.
//
// It keeps a ring buffer of the last L+1 filtered (x, P) of every joint axis
// and the per-step F, Q, and after each frame runs the RTS recursion
// (RTS1–RTS4 of rts_smoother.h) backwards from the newest frame k to k−L.
// Because the RTS step at frame i needs only x_{i+1|k} and the filtered
// quantities of frames i..i+1, x_{k−L|k} from the window equals entry k−L of a
// full RTS over frames 0..k: exact for the KF, the same approximation as the
// full RTS for EKF/UKF/TKF. Cost O(L) per joint axis per frame, latency L
// frames. The state's vectors are sized once: Push allocates nothing.
//
//   absl::StatusOr<FixedLagSmoother> smoother = FixedLagSmoother::Create(J, {/*lag_frames=*/10});
//   FixedLagState lag = smoother->InitialState();
//   bank.Step(frame, bank_state);  smoother->Push(bank_state, lag);
//   if (lag.has_output) Eigen::Vector3d p = lag.position_m(j);  // frame lag.output_frame_index
#ifndef MOCAP_CORE_FILTERS_FIXED_LAG_SMOOTHER_H_
#define MOCAP_CORE_FILTERS_FIXED_LAG_SMOOTHER_H_

#include <cstdint>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/filters/filter_bank.h"
#include "core/filters/kalman_filter.h"
#include "core/motion/motion.h"

namespace mocap::filters {

// The window and the latest output. Plain value, sized once by InitialState().
// Slot s of the ring holds one frame; joint j, axis i of it is at
// filtered[(s·J + j)·3 + i].
struct FixedLagState {
  std::vector<AxisState> filtered;              // (L+1)·J·3 filtered states
  std::vector<Eigen::Matrix2d> transitions;     // L+1: F into the slot's frame
  std::vector<Eigen::Matrix2d> process_noises;  // L+1: Q into the slot's frame
  std::vector<char> initialized;                // (L+1)·J
  std::vector<char> restarted;                  // (L+1)·J
  std::vector<int64_t> capture_time_us;         // L+1
  int count = 0;                                // frames in the window, ≤ L+1
  int newest = -1;                              // slot of the newest frame
  int64_t frames_pushed = 0;

  // x_{k−L|k} of every joint, valid once has_output (from frame L on).
  bool has_output = false;
  int64_t output_frame_index = 0;        // k − L, counted from the first Push
  int64_t output_capture_time_us = 0;    // capture time of that frame
  std::vector<AxisState> output;         // J·3 smoothed states
  std::vector<char> output_initialized;  // J

  // Smoothed position (NaN if the joint was not initialised at that frame),
  // velocity and 3×3 position covariance of the output frame.
  Eigen::Vector3d position_m(int joint) const;
  Eigen::Vector3d velocity_mps(int joint) const;
  Eigen::Matrix3d position_covariance_m2(int joint) const;
};

class FixedLagSmoother final {
 public:
  // Copyable value type.
  struct Options {
    int lag_frames = 10;  // L: latency in frames, ≥ 0 (0 = the filtered state)

    absl::Status Validate() const;
  };

  // INVALID_ARGUMENT for joint_count < 1 or bad options.
  static absl::StatusOr<FixedLagSmoother> Create(int joint_count, const Options& options);

  int joint_count() const { return joint_count_; }
  const Options& options() const { return options_; }

  FixedLagState InitialState() const;

  // Appends the bank's newest frame (call once after every FilterBank::Step)
  // and, once the window holds L+1 frames, computes x_{k−L|k}.
  // FAILED_PRECONDITION if either state has the wrong size. Allocates nothing.
  absl::Status Push(const BankState& bank_state, FixedLagState& state) const;

  // Every frame in the window (oldest first) smoothed given the newest: what
  // to emit at the end of a stream for the last L frames. Allocates.
  std::vector<motion::Positions> SmoothWindow(const FixedLagState& state) const;

 private:
  FixedLagSmoother(int joint_count, const Options& options)
      : joint_count_(joint_count), options_(options) {}

  int joint_count_;
  Options options_;
};

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_FIXED_LAG_SMOOTHER_H_
