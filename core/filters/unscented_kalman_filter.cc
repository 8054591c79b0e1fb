#include "core/filters/unscented_kalman_filter.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace mocap::filters {
namespace {

constexpr int kN = UnscentedKalmanFilter::kStateDimension;
constexpr int kPoints = UnscentedKalmanFilter::kSigmaPointCount;

// Lower Cholesky factor of a 2×2 symmetric matrix. Written out (no solve is
// involved, only a square root of P); a round-off negative pivot is clamped
// to 0 so that a barely semi-definite P still gives sigma points.
Eigen::Matrix2d CholeskyLower(const Eigen::Matrix2d& A) {
  Eigen::Matrix2d L = Eigen::Matrix2d::Zero();
  L(0, 0) = std::sqrt(std::max(A(0, 0), 0.0));
  L(1, 0) = L(0, 0) > 0.0 ? A(1, 0) / L(0, 0) : 0.0;
  L(1, 1) = std::sqrt(std::max(A(1, 1) - L(1, 0) * L(1, 0), 0.0));
  return L;
}

}  // namespace

absl::Status UnscentedKalmanFilter::Options::Validate() const {
  if (!std::isfinite(alpha) || !(alpha > 0.0) || alpha > 1.0) {
    return absl::InvalidArgumentError(absl::StrCat("alpha must be in (0, 1], got ", alpha));
  }
  if (!std::isfinite(beta) || beta < 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("beta must be finite and ≥ 0, got ", beta));
  }
  if (!std::isfinite(kappa) || !(kN + kappa > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("kappa must be finite with n + kappa > 0 (n = ", kN, "), got ", kappa));
  }
  return absl::OkStatus();
}

absl::StatusOr<UnscentedKalmanFilter> UnscentedKalmanFilter::Create(const Options& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  return UnscentedKalmanFilter(options);
}

UnscentedKalmanFilter::UnscentedKalmanFilter(const Options& options) : options_(options) {
  const double alpha2 = options_.alpha * options_.alpha;
  lambda_ = alpha2 * (kN + options_.kappa) - kN;  // λ = α²(n + κ) − n
  const double scale = kN + lambda_;
  mean_weights_.setConstant(1.0 / (2.0 * scale));  // Wm_i = Wc_i = 1/(2(n+λ))
  covariance_weights_ = mean_weights_;
  mean_weights_[0] = lambda_ / scale;                                        // Wm0 = λ/(n+λ)
  covariance_weights_[0] = mean_weights_[0] + 1.0 - alpha2 + options_.beta;  // Wc0
}

Eigen::Matrix<double, kN, kPoints> UnscentedKalmanFilter::SigmaPoints(
    const AxisState& state) const {
  const Eigen::Matrix2d U = CholeskyLower((kN + lambda_) * state.P);  // U Uᵀ = (n+λ) P
  Eigen::Matrix<double, kN, kPoints> chi;
  chi.col(0) = state.x;
  for (int i = 0; i < kN; ++i) {
    chi.col(1 + i) = state.x + U.col(i);
    chi.col(1 + kN + i) = state.x - U.col(i);
  }
  return chi;
}

AxisState UnscentedKalmanFilter::Predict(const AxisState& state, const Eigen::Matrix2d& F,
                                         const Eigen::Matrix2d& Q) const {
  const Eigen::Matrix<double, kN, kPoints> chi = SigmaPoints(state);
  Eigen::Matrix<double, kN, kPoints> propagated;
  propagated.noalias() = F * chi;  // χ_i ← f(χ_i)
  AxisState predicted;
  // x⁻ = Σ Wm_i f(χ_i), as a deviation from f(χ0).
  Eigen::Vector2d mean_offset = Eigen::Vector2d::Zero();
  for (int i = 1; i < kPoints; ++i) {
    mean_offset += mean_weights_[i] * (propagated.col(i) - propagated.col(0));
  }
  predicted.x = propagated.col(0) + mean_offset;
  // P⁻ = Σ Wc_i (f(χ_i) − x⁻)(f(χ_i) − x⁻)ᵀ + Q
  predicted.P = Q;
  for (int i = 0; i < kPoints; ++i) {
    const Eigen::Vector2d d = propagated.col(i) - predicted.x;
    predicted.P.noalias() += covariance_weights_[i] * d * d.transpose();
  }
  predicted.P(0, 1) = predicted.P(1, 0) = 0.5 * (predicted.P(0, 1) + predicted.P(1, 0));
  return predicted;
}

AxisUpdate UnscentedKalmanFilter::Update(const AxisState& predicted, double measurement_m,
                                         double variance_m2, const AxisBand& band) const {
  const Eigen::Matrix<double, kN, kPoints> chi = SigmaPoints(predicted);
  Eigen::Matrix<double, 1, kPoints> Z;  // Z_i = h(χ_i) = clip(p_i, T_L, T_U)
  for (int i = 0; i < kPoints; ++i) Z[i] = band.Clip(chi(0, i));
  const double censored = band.Clip(measurement_m);
  AxisUpdate update;
  update.clipped = censored != measurement_m;
  if (Z.maxCoeff() == Z.minCoeff()) {
    // Every sigma point clipped to the same value: Pxz = 0, K = 0, no update.
    update.state = predicted;
    update.coasted = true;
    return update;
  }
  double z_hat = Z[0];  // ẑ = Σ Wm_i Z_i, as a deviation from Z_0
  for (int i = 1; i < kPoints; ++i) z_hat += mean_weights_[i] * (Z[i] - Z[0]);
  double innovation_variance = variance_m2;         // S = Σ Wc_i (Z_i − ẑ)² + r
  Eigen::Vector2d cross = Eigen::Vector2d::Zero();  // Pxz = Σ Wc_i (χ_i − x⁻)(Z_i − ẑ)
  for (int i = 0; i < kPoints; ++i) {
    const double dz = Z[i] - z_hat;
    innovation_variance += covariance_weights_[i] * dz * dz;
    cross += covariance_weights_[i] * (chi.col(i) - predicted.x) * dz;
  }
  const Eigen::Vector2d gain = cross / innovation_variance;  // K = Pxz S⁻¹
  update.state.x = predicted.x + gain * (censored - z_hat);
  update.state.P = predicted.P - innovation_variance * gain * gain.transpose();  // P⁻ − K S Kᵀ
  return update;
}

}  // namespace mocap::filters
