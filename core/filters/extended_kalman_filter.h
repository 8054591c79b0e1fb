// The extended Kalman filter baseline, per axis: the constant-velocity model
// with censoring as the measurement nonlinearity (algorithms.md §2.1(a)).
//
// With the linear CV model an EKF is the KF; the nonlinearity that makes it a
// distinct baseline is the censored observation h(x) = clip(H x, T_L, T_U).
// Its Jacobian at the prediction is, per axis,
//
//   H_ii = 1  if T_L < (H x⁻)_i < T_U,   else 0   (the clip is flat outside)
//
// so inside the band the update is the KF update with the censored (clipped)
// measurement y = clip(z) and innovation y − h(x⁻); outside it H_ii = 0, the
// gain is 0 and the axis coasts on its prediction (AxisUpdate::coasted). With
// an infinite band it equals KalmanUpdateAxis exactly.
//
//   AxisBand band{0.9, 1.1};
//   AxisUpdate u = ExtendedUpdateAxis(predicted, /*measurement_m=*/1.5, 0.0049, band);
//   // u.clipped: 1.5 was fed as 1.1
#ifndef MOCAP_CORE_FILTERS_EXTENDED_KALMAN_FILTER_H_
#define MOCAP_CORE_FILTERS_EXTENDED_KALMAN_FILTER_H_

#include "core/filters/kalman_filter.h"

namespace mocap::filters {

// EKF update of one axis against a censoring band (see above).
AxisUpdate ExtendedUpdateAxis(const AxisState& predicted, double measurement_m, double variance_m2,
                              const AxisBand& band);

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_EXTENDED_KALMAN_FILTER_H_
