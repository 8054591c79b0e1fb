// The per-axis Kalman filter: one 2-state [p, v] filter with a scalar
// position measurement, the building block of every filter in this folder.
//
// The 6-state joint filter of paper.md eq. 1–6 is exactly three of these (the
// decoupling of algorithms.md §1.1: F, Q, H, R and P0 are axis-separable, so P
// stays block-diagonal per axis). The update then needs no matrix inverse:
//
//   (14)  x⁻ = F x̂,  (15)  P⁻ = F P Fᵀ + Q
//         S  = P⁻₀₀ + r                 (innovation variance, r = σ² of the axis)
//         K  = P⁻ Hᵀ / S = P⁻.col(0) / S
//         x̂  = x⁻ + K (z − x⁻₀),   P = P⁻ − K S Kᵀ
//
// AxisBand is the censoring band [T_L, T_U] of one axis (paper eq. 7–8); the
// nonlinear filters (extended, unscented, Tobit) read it, the KF ignores it.
//
//   AxisState s{Eigen::Vector2d(0.0, 0.0), model.InitialCovariance(0.0049)};
//   s = PredictAxis(s, model.Transition(dt_s), model.ProcessNoise(dt_s));
//   s = KalmanUpdateAxis(s, /*measurement_m=*/0.01, /*variance_m2=*/0.0049).state;
#ifndef MOCAP_CORE_FILTERS_KALMAN_FILTER_H_
#define MOCAP_CORE_FILTERS_KALMAN_FILTER_H_

#include <algorithm>
#include <cmath>
#include <limits>

#include "Eigen/Core"

namespace mocap::filters {

// State of one axis of one joint: x = [p (m), v (m/s)] and its 2×2 covariance
// P (m², m²/s, m²/s²). A plain value; a checkpoint copies it.
struct AxisState {
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  Eigen::Matrix2d P = Eigen::Matrix2d::Identity();
};

// Censoring thresholds of one axis, metres: y = clip(y*, lower_m, upper_m)
// (paper eq. 9). Infinite bounds censor nothing.
struct AxisBand {
  double lower_m = -std::numeric_limits<double>::infinity();  // T_L
  double upper_m = std::numeric_limits<double>::infinity();   // T_U

  bool IsInfinite() const { return std::isinf(lower_m) && std::isinf(upper_m); }
  // The Tobit observation of a measurement (algorithms.md §1.5 item 1).
  double Clip(double measurement_m) const {
    return std::min(std::max(measurement_m, lower_m), upper_m);
  }
};

// Result of one axis update.
struct AxisUpdate {
  AxisState state;       // x̂_{k|k}, P_{k|k}
  bool clipped = false;  // the measurement lay outside the band and was clipped to it
  bool coasted = false;  // the measurement carried no information: x̂ = x⁻ (see each filter)
};

// (14)–(15) Prediction over one step with per-axis F and Q. P⁻ is
// re-symmetrised so that long runs stay exactly symmetric.
AxisState PredictAxis(const AxisState& state, const Eigen::Matrix2d& F, const Eigen::Matrix2d& Q);

// Kalman update with a scalar position measurement of variance variance_m2 (> 0).
// Never clips, never coasts.
AxisUpdate KalmanUpdateAxis(const AxisState& predicted, double measurement_m, double variance_m2);

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_KALMAN_FILTER_H_
