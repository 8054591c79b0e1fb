#include "core/filters/extended_kalman_filter.h"

namespace mocap::filters {

AxisUpdate ExtendedUpdateAxis(const AxisState& predicted, double measurement_m, double variance_m2,
                              const AxisBand& band) {
  const double censored = band.Clip(measurement_m);  // y = clip(z, T_L, T_U)  (9)
  const double predicted_position = predicted.x[0];
  const bool inside = predicted_position > band.lower_m && predicted_position < band.upper_m;
  AxisUpdate update;
  if (!inside) {
    // H = ∂clip/∂p at x⁻ = 0: K = 0, x̂ = x⁻, P = P⁻.
    update.state = predicted;
    update.coasted = true;
  } else {
    // H = 1: h(x⁻) = H x⁻, so this is the KF update with the censored measurement.
    update = KalmanUpdateAxis(predicted, censored, variance_m2);
  }
  update.clipped = censored != measurement_m;
  return update;
}

}  // namespace mocap::filters
