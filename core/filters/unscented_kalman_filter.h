// UnscentedKalmanFilter: the unscented baseline, per axis (n = 2 states
// [p, v]), with van der Merwe's scaled sigma points (algorithms.md §2.2) and
// censoring as the measurement nonlinearity h(x) = clip(H x, T_L, T_U)
// (§2.1(a)): the sigma points are pushed through the clip.
//
//   λ = α²(n + κ) − n;   U = chol((n + λ) P) (columns of the lower factor)
//   χ0 = x,  χ_i = x + U_i,  χ_{n+i} = x − U_i
//   Wm0 = λ/(n+λ),  Wc0 = Wm0 + 1 − α² + β,  Wm_i = Wc_i = 1/(2(n+λ))
//   predict:  x⁻ = Σ Wm_i F χ_i,  P⁻ = Σ Wc_i (F χ_i − x⁻)(·)ᵀ + Q
//   update:   Z_i = clip(χ⁻_i,0),  ẑ = Σ Wm_i Z_i,  S = Σ Wc_i (Z_i − ẑ)² + r,
//             Pxz = Σ Wc_i (χ⁻_i − x⁻)(Z_i − ẑ),  K = Pxz / S,
//             x̂ = x⁻ + K (clip(z) − ẑ),  P = P⁻ − K S Kᵀ
//
// Means are accumulated as deviations from the central point (x = χ0 + Σ W_i
// (χ_i − χ0), the same sum because Σ Wm = 1), so a small α with its large
// negative Wm0 does not cancel catastrophically. The unscented transform is
// exact for linear maps, so with an infinite band this equals the KF (to
// rounding). Per axis, because the model is axis-separable (§1.1); this is a
// choice: a 6-state UKF would scale its sigma points with n = 6.
//
// Defaults α = 1, β = 2, κ = 3 − n = 1: a small α (FilterPy's 1e-3) puts every
// sigma point within 1e-3 σ of the mean, so the clip is seen only when the
// mean itself is at the band edge and the UKF collapses to the EKF; α = 1
// spreads them to ±√3 σ, where the probability of censoring shows.
//
//   absl::StatusOr<UnscentedKalmanFilter> ukf = UnscentedKalmanFilter::Create({});
//   AxisState predicted = ukf->Predict(state, F, Q);
//   AxisUpdate u = ukf->Update(predicted, measurement_m, variance_m2, band);
#ifndef MOCAP_CORE_FILTERS_UNSCENTED_KALMAN_FILTER_H_
#define MOCAP_CORE_FILTERS_UNSCENTED_KALMAN_FILTER_H_

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/field_visitor.h"
#include "core/filters/kalman_filter.h"

namespace mocap::filters {

class UnscentedKalmanFilter final {
 public:
  // Copyable value type.
  static constexpr int kStateDimension = 2;   // n: [p, v] per axis
  static constexpr int kSigmaPointCount = 5;  // 2n + 1

  struct Options {
    double alpha = 1.0;  // α ∈ (0, 1]: spread of the sigma points around the mean
    double beta = 2.0;   // β ≥ 0: prior knowledge of the distribution (2 = Gaussian)
    double kappa = 1.0;  // κ: secondary scaling, 3 − n for n = 2; n + κ must be > 0

    // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("alpha", alpha);
      v("beta", beta);
      v("kappa", kappa);
    }

    absl::Status Validate() const;
  };

  static absl::StatusOr<UnscentedKalmanFilter> Create(const Options& options);

  const Options& options() const { return options_; }
  double lambda() const { return lambda_; }
  // Weights of χ0..χ_2n for the mean and the covariance.
  const Eigen::Matrix<double, kSigmaPointCount, 1>& mean_weights() const { return mean_weights_; }
  const Eigen::Matrix<double, kSigmaPointCount, 1>& covariance_weights() const {
    return covariance_weights_;
  }

  // The 2n + 1 sigma points of (x, P), one per column.
  Eigen::Matrix<double, kStateDimension, kSigmaPointCount> SigmaPoints(
      const AxisState& state) const;

  // Sigma points pushed through F; equals PredictAxis up to rounding.
  AxisState Predict(const AxisState& state, const Eigen::Matrix2d& F,
                    const Eigen::Matrix2d& Q) const;

  // Sigma points of the prediction pushed through clip(·, band). coasted when
  // every sigma point maps to the same value (all clipped to one threshold, or
  // a zero-width band): then Pxz = 0 and K = 0.
  AxisUpdate Update(const AxisState& predicted, double measurement_m, double variance_m2,
                    const AxisBand& band) const;

 private:
  explicit UnscentedKalmanFilter(const Options& options);

  Options options_;
  double lambda_ = 0.0;
  Eigen::Matrix<double, kSigmaPointCount, 1> mean_weights_;
  Eigen::Matrix<double, kSigmaPointCount, 1> covariance_weights_;
};

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_UNSCENTED_KALMAN_FILTER_H_
