#include "core/filters/kalman_filter.h"

#include <cassert>

namespace mocap::filters {

AxisState PredictAxis(const AxisState& state, const Eigen::Matrix2d& F, const Eigen::Matrix2d& Q) {
  AxisState predicted;
  predicted.x.noalias() = F * state.x;                      // (14) x⁻ = F x̂
  predicted.P.noalias() = F * state.P * F.transpose() + Q;  // (15) P⁻ = F P Fᵀ + Q
  predicted.P(0, 1) = predicted.P(1, 0) = 0.5 * (predicted.P(0, 1) + predicted.P(1, 0));
  return predicted;
}

AxisUpdate KalmanUpdateAxis(const AxisState& predicted, double measurement_m, double variance_m2) {
  assert(variance_m2 > 0.0);
  const double innovation_variance = predicted.P(0, 0) + variance_m2;     // S = H P⁻ Hᵀ + r
  const Eigen::Vector2d gain = predicted.P.col(0) / innovation_variance;  // K = P⁻ Hᵀ S⁻¹
  AxisUpdate update;
  update.state.x = predicted.x + gain * (measurement_m - predicted.x[0]);  // x̂ = x⁻ + K (z − H x⁻)
  // P = P⁻ − K S Kᵀ = (I − K H) P⁻, written in the form that is symmetric by construction.
  update.state.P = predicted.P - innovation_variance * gain * gain.transpose();
  return update;
}

}  // namespace mocap::filters
