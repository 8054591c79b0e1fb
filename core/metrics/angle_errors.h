// AngleErrors: joint-angle RMSE of an estimate against the truth, per angle
// and their mean (algorithms.md §6). Inputs are K×A matrices, row k = frame,
// column a = angle (the skeleton's angle order, core/angles), in degrees.
// With V_a = the frames where both θ̂_{k,a} and θ_{k,a} are finite:
//
//   (A1) RMSE_a    = sqrt( Σ_{k∈V_a} (θ̂_{k,a} − θ_{k,a})² / |V_a| )   (NaN when V_a is empty)
//   (A2) mean RMSE = Σ_a RMSE_a / #{a : V_a non-empty}
//
// A pair where either side is NaN or infinite (an angle that could not be
// computed) is skipped and counted. Differences are not wrapped: the clinical
// angles stay well inside ±180°. Two forms that agree: CompareAngles over two
// matrices and AngleErrorAccumulator, one frame (row) at a time.
//
//   absl::StatusOr<AngleErrors> angles = CompareAngles(refined_deg, truth_deg);
//   angles->rmse_deg[0];     // (A1) of the first angle
//   angles->mean_rmse_deg;   // (A2)
#ifndef MOCAP_CORE_METRICS_ANGLE_ERRORS_H_
#define MOCAP_CORE_METRICS_ANGLE_ERRORS_H_

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace mocap::metrics {

struct AngleErrors {
  int frame_count = 0;         // K
  int angle_count = 0;         // A
  Eigen::VectorXd rmse_deg;    // (A1), A, degrees
  Eigen::VectorXi counted;     // |V_a|: pairs that entered (A1), A
  Eigen::VectorXi skipped;     // K − |V_a|: pairs with a NaN or infinity, A
  double mean_rmse_deg = 0.0;  // (A2), degrees; NaN when no angle has a pair
};

// (A1)-(A2); INVALID_ARGUMENT unless both are K×A with K ≥ 1.
absl::StatusOr<AngleErrors> CompareAngles(const Eigen::MatrixXd& estimate_deg,
                                          const Eigen::MatrixXd& truth_deg);

// (A1)-(A2) accumulated one frame of A angles at a time. Allocates only in the
// constructor.
class AngleErrorAccumulator final {
 public:
  // Copyable and movable value type.
  explicit AngleErrorAccumulator(int angle_count);

  // Adds one frame; INVALID_ARGUMENT unless both have A entries.
  absl::Status Add(const Eigen::VectorXd& estimate_deg, const Eigen::VectorXd& truth_deg);

  int frame_count() const { return frame_count_; }

  // The errors so far; FAILED_PRECONDITION before the first Add.
  absl::StatusOr<AngleErrors> Result() const;

 private:
  int angle_count_;
  int frame_count_ = 0;
  Eigen::VectorXd sum_squared_deg2_;  // Σ_{k∈V_a} (θ̂ − θ)²
  Eigen::VectorXi counted_;           // |V_a|
};

}  // namespace mocap::metrics

#endif  // MOCAP_CORE_METRICS_ANGLE_ERRORS_H_
