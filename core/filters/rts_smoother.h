// The Rauch–Tung–Striebel smoother over the per-axis filter history, and the
// whole-recording helpers that run a FilterBank and smooth its output
// (algorithms.md §4.3).
//
// Backward pass over the filtered (x_{k|k}, P_{k|k}) of one axis, with F_{k+1},
// Q_{k+1} the transition into frame k+1:
//
//   (RTS1) P_{k+1|k} = F P_{k|k} Fᵀ + Q
//   (RTS2) C_k       = P_{k|k} Fᵀ P_{k+1|k}⁻¹          (LLT solve, no inverse)
//   (RTS3) x_{k|N}   = x_{k|k} + C_k (x_{k+1|N} − F x_{k|k})
//   (RTS4) P_{k|N}   = P_{k|k} + C_k (P_{k+1|N} − P_{k+1|k}) C_kᵀ
//
// Exact for the linear KF; for the EKF/UKF/TKF it is the same recursion on
// their (x, P), an approximation (§4.3). A frame where the filter was
// (re)initialised has no link to the frame before: the recursion restarts
// there (x_{k|N} = x_{k|k} for the frame before a restart).
//
//   std::vector<AxisFilterStep> history = ...;          // one axis, frames 0..N−1
//   std::vector<AxisState> smoothed = RtsSmoothAxis(history);
//   absl::StatusOr<motion::Recording> s = RtsSmoothRecording(*bank, take);
#ifndef MOCAP_CORE_FILTERS_RTS_SMOOTHER_H_
#define MOCAP_CORE_FILTERS_RTS_SMOOTHER_H_

#include <vector>

#include "Eigen/Core"
#include "absl/status/statusor.h"
#include "core/filters/filter_bank.h"
#include "core/filters/kalman_filter.h"
#include "core/motion/motion.h"

namespace mocap::filters {

// One frame k of one axis filter's history.
struct AxisFilterStep {
  AxisState filtered;                                        // x_{k|k}, P_{k|k}
  Eigen::Matrix2d transition = Eigen::Matrix2d::Identity();  // F_k: frame k−1 → k
  Eigen::Matrix2d process_noise = Eigen::Matrix2d::Zero();   // Q_k
  bool restart = false;  // (re)initialised at frame k: F_k, Q_k unused
};

// (RTS1)–(RTS4): the smoothed state of frame k from its filtered state, the
// smoothed state of frame k+1 and the transition F, Q into frame k+1.
AxisState RtsBackwardStep(const AxisState& filtered, const AxisState& smoothed_next,
                          const Eigen::Matrix2d& F_next, const Eigen::Matrix2d& Q_next);

// The full RTS pass over a whole history (same length out).
std::vector<AxisState> RtsSmoothAxis(const std::vector<AxisFilterStep>& history);

// Runs the bank over every frame of the recording from InitialState() and
// returns the filtered positions as a recording (same skeleton, times,
// rate; source suffixed). A joint not yet initialised has NaN positions and
// confidence 0; the others confidence 1. Errors are the bank's Step errors.
absl::StatusOr<motion::Recording> FilterRecording(const FilterBank& bank,
                                                  const motion::Recording& recording);

// As FilterRecording, then the exact RTS pass per joint axis over the whole
// recording (offline; memory O(frames·joints)).
absl::StatusOr<motion::Recording> RtsSmoothRecording(const FilterBank& bank,
                                                     const motion::Recording& recording);

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_RTS_SMOOTHER_H_
