#include "core/filters/tobit_kalman_filter.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace mocap::filters {
namespace {

constexpr double kInvSqrt2 = 0.70710678118654752440;
constexpr double kInvSqrt2Pi = 0.39894228040143267794;
// Floor of the truncated variance, as a fraction of σ²: guards against round-off
// making it ≤ 0 when the band is far narrower than σ.
constexpr double kMinTruncatedVarianceFraction = 1e-12;

// Upper tail 1 − Φ(z), accurate for large z.
double UpperTail(double z) { return 0.5 * std::erfc(z * kInvSqrt2); }

}  // namespace

double StandardNormalCdf(double z) { return 0.5 * std::erfc(-z * kInvSqrt2); }

double StandardNormalPdf(double z) { return kInvSqrt2Pi * std::exp(-0.5 * z * z); }

TobitMoments ComputeTobitMoments(double mean_m, double sigma_m, const AxisBand& band,
                                 double max_abs_z) {
  assert(sigma_m > 0.0);
  const bool has_low = std::isfinite(band.lower_m);
  const bool has_high = std::isfinite(band.upper_m);
  TobitMoments m;
  // α = (T_L − μ)/σ, β = (T_U − μ)/σ, clamped to ±max_abs_z (§1.5 item 4).
  m.alpha =
      has_low ? std::clamp((band.lower_m - mean_m) / sigma_m, -max_abs_z, max_abs_z) : -max_abs_z;
  m.beta =
      has_high ? std::clamp((band.upper_m - mean_m) / sigma_m, -max_abs_z, max_abs_z) : max_abs_z;
  // An infinite threshold censors nothing: its probability and density terms are 0.
  m.p_low = has_low ? StandardNormalCdf(m.alpha) : 0.0;  // p_L = Φ(α)
  m.p_high = has_high ? UpperTail(m.beta) : 0.0;         // p_H = 1 − Φ(β)
  // p_U = Φ(β) − Φ(α), in the form that does not cancel in either tail.
  if (!has_low && !has_high) {
    m.p_uncensored = 1.0;
  } else if (has_low && m.alpha > 0.0) {
    m.p_uncensored = UpperTail(m.alpha) - m.p_high;
  } else if (has_high && m.beta < 0.0) {
    m.p_uncensored = StandardNormalCdf(m.beta) - m.p_low;
  } else {
    m.p_uncensored = 1.0 - m.p_low - m.p_high;
  }
  m.p_uncensored = std::max(m.p_uncensored, 0.0);
  const double pdf_low = has_low ? StandardNormalPdf(m.alpha) : 0.0;   // φ(α)
  const double pdf_high = has_high ? StandardNormalPdf(m.beta) : 0.0;  // φ(β)
  const double variance = sigma_m * sigma_m;
  if (m.p_uncensored > 0.0) {
    m.lambda = (pdf_low - pdf_high) / m.p_uncensored;   // λ = (φ(α) − φ(β))/p_U
    m.uncensored_mean_m = mean_m + sigma_m * m.lambda;  // E[y*|unc] = μ + σλ
    // Var[y*|unc] = σ² [1 + (αφ(α) − βφ(β))/p_U − λ²]
    const double c = m.alpha * pdf_low - m.beta * pdf_high;
    m.truncated_variance_m2 = std::max(variance * (1.0 + c / m.p_uncensored - m.lambda * m.lambda),
                                       kMinTruncatedVarianceFraction * variance);
  } else {
    m.uncensored_mean_m = mean_m;
    m.truncated_variance_m2 = variance;
  }
  // (11) E[y] = p_U (μ + σλ) + p_L T_L + p_H T_U, written around μ so that an
  // infinite threshold (p = 0) adds nothing: μ + σ p_U λ + p_L (T_L − μ) + p_H (T_U − μ)
  // (Σ p = 1).
  m.expected_measurement_m = mean_m + sigma_m * m.p_uncensored * m.lambda;
  if (has_low) m.expected_measurement_m += m.p_low * (band.lower_m - mean_m);
  if (has_high) m.expected_measurement_m += m.p_high * (band.upper_m - mean_m);
  return m;
}

absl::Status TobitKalmanFilter::Options::Validate() const {
  if (!std::isfinite(min_uncensored_probability) || min_uncensored_probability < 0.0 ||
      min_uncensored_probability >= 1.0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "min_uncensored_probability must be in [0, 1), got ", min_uncensored_probability));
  }
  if (!std::isfinite(max_abs_z) || !(max_abs_z > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_abs_z must be finite and > 0, got ", max_abs_z));
  }
  return absl::OkStatus();
}

absl::StatusOr<TobitKalmanFilter> TobitKalmanFilter::Create(const Options& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  return TobitKalmanFilter(options);
}

AxisUpdate TobitKalmanFilter::Update(const AxisState& predicted, double measurement_m,
                                     double variance_m2, const AxisBand& band) const {
  assert(variance_m2 > 0.0);
  const double censored = band.Clip(measurement_m);  // (9) ρ = clip(q, TL, TH)
  AxisUpdate update;
  update.clipped = censored != measurement_m;
  const TobitMoments m =
      ComputeTobitMoments(predicted.x[0], std::sqrt(variance_m2), band, options_.max_abs_z);
  if (m.p_uncensored < options_.min_uncensored_probability || !(m.p_uncensored > 0.0)) {
    update.state = predicted;  // no information: coast (§1.5 item 4)
    update.coasted = true;
    return update;
  }
  const Eigen::Vector2d column = predicted.P.col(0);      // P⁻ Hᵀ
  const Eigen::Vector2d cross = m.p_uncensored * column;  // R_XY = P⁻ Hᵀ P_unc
  // R_YY = P_unc H P⁻ Hᵀ P_unc + R_trunc
  const double innovation_variance =
      m.p_uncensored * m.p_uncensored * predicted.P(0, 0) + m.truncated_variance_m2;
  const Eigen::Vector2d gain = cross / innovation_variance;  // (13) K = R_XY R_YY⁻¹
  update.state.x = predicted.x + gain * (censored - m.expected_measurement_m);  // (16)
  // (17) P = (I − K P_unc H) P⁻ = P⁻ − p_U K (P⁻ Hᵀ)ᵀ; K ∝ P⁻Hᵀ, so this is symmetric.
  update.state.P = predicted.P - m.p_uncensored * gain * column.transpose();
  update.state.P(0, 1) = update.state.P(1, 0) = 0.5 * (update.state.P(0, 1) + update.state.P(1, 0));
  return update;
}

}  // namespace mocap::filters
