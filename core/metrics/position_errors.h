// PositionErrors: how far an estimated skeleton is from the truth, over all
// frames and joints (algorithms.md §6). With e_{k,j} = x̂_{k,j} − x_{k,j} ∈ R³
// for frames k = 1..K and joints j = 1..J:
//
//   (M1) per-coordinate RMSE = sqrt( Σ_{k,j,d} e²_{k,j,d} / (3JK) )   (paper eq. 29)
//   (M2) 3-D RMS distance    = sqrt( Σ_{k,j} ‖e_{k,j}‖² / (JK) ) = √3 · (M1)
//   (M3) MPJPE               = Σ_{k,j} ‖e_{k,j}‖ / (JK)               (mean Euclidean distance)
//   (M4) per joint j: RMSE_j = sqrt( Σ_{k,d} e²_{k,j,d} / (3K) ), MPJPE_j = Σ_k ‖e_{k,j}‖ / K
//
// For i.i.d. N(0, σ²) errors per axis (M1) = σ, (M2) = √3·σ and (M3) =
// 2·sqrt(2/π)·σ (the mean of a χ with 3 degrees of freedom), so the paper's
// "raw RMSE ≈ σ" is (M1). Frames are paired by index; a NaN coordinate makes
// the results NaN (nothing is skipped silently).
//
// Two forms that agree: ComparePositions over two whole recordings, and
// PositionErrorAccumulator, fed one frame pair at a time, for runs too long to
// keep.
//
//   absl::StatusOr<PositionErrors> errors = ComparePositions(refined, truth);
//   errors->per_coordinate_rmse_m;  // (M1), what the paper's tables report
//   errors->mpjpe_m;                // (M3), what pose-estimation papers report
#ifndef MOCAP_CORE_METRICS_POSITION_ERRORS_H_
#define MOCAP_CORE_METRICS_POSITION_ERRORS_H_

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/motion/motion.h"

namespace mocap::metrics {

struct PositionErrors {
  int frame_count = 0;                 // K
  int joint_count = 0;                 // J
  double per_coordinate_rmse_m = 0.0;  // (M1), metres
  double rms_3d_m = 0.0;               // (M2), metres
  double mpjpe_m = 0.0;                // (M3), metres
  Eigen::VectorXd per_joint_rmse_m;    // (M4) per-coordinate RMSE of each joint, J, metres
  Eigen::VectorXd per_joint_mpjpe_m;   // (M4) mean distance of each joint, J, metres
};

// OK when the two can be compared: the same skeleton (name, joint names and
// parents), the same number of frames, at least one, and every frame 3×J.
// INVALID_ARGUMENT saying what differs otherwise.
absl::Status CheckComparable(const motion::Recording& estimate, const motion::Recording& truth);

// (M1)-(M4) over all frame pairs; errors as CheckComparable.
absl::StatusOr<PositionErrors> ComparePositions(const motion::Recording& estimate,
                                                const motion::Recording& truth);

// (M1)-(M4) accumulated one frame pair at a time: per joint Σ‖e‖² and Σ‖e‖.
// Allocates only in the constructor.
class PositionErrorAccumulator final {
 public:
  // Copyable and movable value type.
  explicit PositionErrorAccumulator(int joint_count);

  // Adds one frame pair; INVALID_ARGUMENT unless both are 3×J.
  absl::Status Add(const motion::Positions& estimate_m, const motion::Positions& truth_m);

  int frame_count() const { return frame_count_; }

  // The errors so far; FAILED_PRECONDITION before the first Add.
  absl::StatusOr<PositionErrors> Result() const;

 private:
  int joint_count_;
  int frame_count_ = 0;
  Eigen::VectorXd sum_squared_m2_;  // per joint Σ_k ‖e_{k,j}‖²
  Eigen::VectorXd sum_distance_m_;  // per joint Σ_k ‖e_{k,j}‖
};

}  // namespace mocap::metrics

#endif  // MOCAP_CORE_METRICS_POSITION_ERRORS_H_
