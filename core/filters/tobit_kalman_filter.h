// TobitKalmanFilter: the Tobit Kalman filter update of Allik et al. (paper.md
// §3.2, eq. 13–17), per axis, exactly as algorithms.md §1.3 rebuilds it.
//
// The latent measurement y* = p + w, w ~ N(0, σ²), is observed censored,
// y = clip(y*, T_L, T_U) (eq. 9). With μ = p⁻ (the predicted position):
//
//   α = (T_L − μ)/σ,  β = (T_U − μ)/σ            (both clamped to ±8, §1.5)
//   p_L = Φ(α),  p_H = 1 − Φ(β),  p_U = Φ(β) − Φ(α)      (Φ through erfc)
//   λ = (φ(α) − φ(β)) / p_U
//   E[y*|unc] = μ + σλ
//   (11) E[y] = p_U (μ + σλ) + p_L T_L + p_H T_U
//   Var[y*|unc] = σ² [1 + (αφ(α) − βφ(β))/p_U − λ²]     (truncated variance)
//   R_XY = P⁻ Hᵀ p_U,  R_YY = p_U² H P⁻ Hᵀ + Var[y*|unc]
//   (13) K = R_XY / R_YY
//   (16) x̂ = x⁻ + K (y − E[y])          y = the censored observation
//   (17) P = (I − K p_U H) P⁻
//
// None of the public-code bugs of §1.4: the truncated variance is
// c/p_U + 1 − λ² (not c − p_U + 1 − λ²), P is (I − K p_U H) P⁻, σ is the
// square root of the variance, and there is no additive fudge on σ or p_U.
// Guards (§1.5 item 4): α, β clamped to ±8 before φ, Φ; an infinite
// threshold contributes exactly nothing (p = 0, φ = 0), so with T = ±∞ the
// update is the KF update exactly; p_U < min_uncensored_probability means the
// prediction lies far outside the band: the axis coasts (x̂ = x⁻, P = P⁻,
// AxisUpdate::coasted) and the bank re-initialises a joint that coasts too long.
//
//   absl::StatusOr<TobitKalmanFilter> tkf = TobitKalmanFilter::Create({});
//   AxisUpdate u = tkf->Update(predicted, measurement_m, variance_m2, AxisBand{0.9, 1.1});
//   TobitMoments m = ComputeTobitMoments(/*mean_m=*/1.0, /*sigma_m=*/0.07, AxisBand{0.9, 1.1});
#ifndef MOCAP_CORE_FILTERS_TOBIT_KALMAN_FILTER_H_
#define MOCAP_CORE_FILTERS_TOBIT_KALMAN_FILTER_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/base/field_visitor.h"
#include "core/filters/kalman_filter.h"

namespace mocap::filters {

inline constexpr double kTobitMaxAbsZ = 8.0;  // |α|, |β| clamp of algorithms.md §1.5

// The censoring probabilities and moments of y = clip(y*, T_L, T_U) for
// y* ~ N(mean, σ²), as the TKF uses them.
struct TobitMoments {
  double alpha = 0.0;                   // (T_L − μ)/σ, clamped
  double beta = 0.0;                    // (T_U − μ)/σ, clamped
  double p_low = 0.0;                   // P(y* ≤ T_L)
  double p_high = 0.0;                  // P(y* ≥ T_U)
  double p_uncensored = 1.0;            // P(T_L < y* < T_U)
  double lambda = 0.0;                  // (φ(α) − φ(β))/p_U
  double uncensored_mean_m = 0.0;       // E[y* | uncensored], m
  double expected_measurement_m = 0.0;  // E[y], m (eq. 11)
  double truncated_variance_m2 = 0.0;   // Var[y* | uncensored], m²
};

// Standard normal cdf through erfc (accurate in both tails) and pdf.
double StandardNormalCdf(double z);
double StandardNormalPdf(double z);

// Moments for a latent N(mean_m, sigma_m²); sigma_m > 0. Meaningful only when
// p_uncensored > 0 (the moments conditional on "uncensored" are then 0/0 and
// left at mean_m and σ²).
TobitMoments ComputeTobitMoments(double mean_m, double sigma_m, const AxisBand& band,
                                 double max_abs_z = kTobitMaxAbsZ);

class TobitKalmanFilter final {
 public:
  // Copyable value type.
  struct Options {
    // Below this p_U the measurement counts as absent and the axis coasts (§1.5 item 4).
    double min_uncensored_probability = 1e-9;
    // Clamp of the standardised thresholds α, β before φ and Φ.
    double max_abs_z = kTobitMaxAbsZ;

    // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("min_uncensored_probability", min_uncensored_probability);
      v("max_abs_z", max_abs_z);
    }

    absl::Status Validate() const;
  };

  static absl::StatusOr<TobitKalmanFilter> Create(const Options& options);

  const Options& options() const { return options_; }

  // One TKF update of one axis (eq. 13, 16, 17 with the moments above).
  // clipped: the measurement was outside [T_L, T_U] and fed as the threshold.
  AxisUpdate Update(const AxisState& predicted, double measurement_m, double variance_m2,
                    const AxisBand& band) const;

 private:
  explicit TobitKalmanFilter(const Options& options) : options_(options) {}

  Options options_;
};

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_TOBIT_KALMAN_FILTER_H_
