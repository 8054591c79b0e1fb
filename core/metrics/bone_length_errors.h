// BoneLengthErrors: how well an estimate keeps the bones rigid, against the
// true constant lengths (algorithms.md §6). With L_m(k) the length of bone m
// in frame k of the estimate (m = 1..M bones, k = 1..K) and L_m^ref the
// reference:
//
//   (B1) mean over time  L̄_m = Σ_k L_m(k) / K
//   (B2) SD over time    σ_m = sqrt( Σ_k (L_m(k) − L̄_m)² / K )        (population, /K)
//   (B3) bone-length RMSE   = sqrt( Σ_{k,m} (L_m(k) − L_m^ref)² / (MK) ),
//        per bone            sqrt( Σ_k (L_m(k) − L_m^ref)² / K )
//   (B4) mean absolute error = Σ_{k,m} |L_m(k) − L_m^ref| / (MK)        (the paper's S/M, averaged)
//
// The reference defaults to the truth's own lengths in its frame 0. Two
// forms that agree: CompareBoneLengths over a whole recording (two passes),
// and BoneLengthAccumulator, one frame at a time (Welford's update for the SD).
//
//   absl::StatusOr<BoneLengthErrors> bones = CompareBoneLengths(refined, truth);
//   bones->rmse_m;   // (B3)
//   bones->sd_m[0];  // (B2) of the first bone
#ifndef MOCAP_CORE_METRICS_BONE_LENGTH_ERRORS_H_
#define MOCAP_CORE_METRICS_BONE_LENGTH_ERRORS_H_

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"

namespace mocap::metrics {

struct BoneLengthErrors {
  int frame_count = 0;                 // K
  int bone_count = 0;                  // M
  double rmse_m = 0.0;                 // (B3) over all bones and frames, metres
  double mean_absolute_error_m = 0.0;  // (B4), metres
  double mean_sd_m = 0.0;              // Σ_m σ_m / M, metres
  Eigen::VectorXd reference_m;         // L_m^ref, M, metres
  Eigen::VectorXd mean_m;              // (B1), M, metres
  Eigen::VectorXd sd_m;                // (B2), M, metres
  Eigen::VectorXd per_bone_rmse_m;     // (B3) per bone, M, metres
};

// (B1)-(B4) of the estimate against the given lengths (skeleton bone order).
// INVALID_ARGUMENT when there are no frames, a frame is not 3×J, or the
// reference does not have one finite length per bone.
absl::StatusOr<BoneLengthErrors> CompareBoneLengths(const motion::Recording& estimate,
                                                    const Eigen::VectorXd& reference_m);

// The same against the truth's lengths in its frame 0; INVALID_ARGUMENT as
// CheckComparable (position_errors.h) too.
absl::StatusOr<BoneLengthErrors> CompareBoneLengths(const motion::Recording& estimate,
                                                    const motion::Recording& truth);

// (B1)-(B4) accumulated one estimated pose at a time.
class BoneLengthAccumulator final {
 public:
  // Copyable and movable value type.
  // INVALID_ARGUMENT unless reference_m has one finite length per bone.
  static absl::StatusOr<BoneLengthAccumulator> Create(const skeleton::Skeleton& skeleton,
                                                      const Eigen::VectorXd& reference_m);

  // Adds one pose; INVALID_ARGUMENT unless it is 3×J.
  absl::Status Add(const motion::Positions& estimate_m);

  int frame_count() const { return frame_count_; }

  // The errors so far; FAILED_PRECONDITION before the first Add.
  absl::StatusOr<BoneLengthErrors> Result() const;

 private:
  BoneLengthAccumulator(skeleton::Skeleton skeleton, Eigen::VectorXd reference_m);

  skeleton::Skeleton skeleton_;
  Eigen::VectorXd reference_m_;
  int frame_count_ = 0;
  Eigen::VectorXd mean_m_;                 // running L̄_m
  Eigen::VectorXd sum_squared_deviation_;  // Welford M2: Σ (L − L̄)², m²
  Eigen::VectorXd sum_squared_error_;      // Σ (L − L^ref)², m²
  Eigen::VectorXd sum_absolute_error_;     // Σ |L − L^ref|, m
};

}  // namespace mocap::metrics

#endif  // MOCAP_CORE_METRICS_BONE_LENGTH_ERRORS_H_
