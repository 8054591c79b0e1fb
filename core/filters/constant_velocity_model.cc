#include "core/filters/constant_velocity_model.h"

#include <cassert>
#include <cmath>
#include <cstdint>

#include "absl/strings/str_cat.h"

namespace mocap::filters {

MeasurementNoise MeasurementNoise::FromSigmas(const Eigen::Vector3d& sigmas_m) {
  MeasurementNoise noise;
  noise.variances_m2 = sigmas_m.cwiseAbs2();
  return noise;
}

MeasurementNoise MeasurementNoise::FromSigma(double sigma_m) {
  return FromSigmas(Eigen::Vector3d::Constant(sigma_m));
}

absl::Status MeasurementNoise::Validate() const {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(variances_m2[i]) || !(variances_m2[i] > 0.0)) {
      return absl::InvalidArgumentError(absl::StrCat("measurement noise variance of axis ", i,
                                                     " must be finite and > 0, got ",
                                                     variances_m2[i]));
    }
  }
  return absl::OkStatus();
}

absl::Status ConstantVelocityModel::Options::Validate() const {
  if (!std::isfinite(process_noise) || !(process_noise > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("process_noise must be finite and > 0, got ", process_noise));
  }
  if (!std::isfinite(nominal_rate_hz) || !(nominal_rate_hz > 0.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("nominal_rate_hz must be finite and > 0, got ", nominal_rate_hz));
  }
  if (!std::isfinite(initial_velocity_sigma_mps) || !(initial_velocity_sigma_mps > 0.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "initial_velocity_sigma_mps must be finite and > 0, got ", initial_velocity_sigma_mps));
  }
  return absl::OkStatus();
}

ConstantVelocityModel::ConstantVelocityModel(const Options& options) : options_(options) {
  assert(options_.Validate().ok());
}

double ConstantVelocityModel::StepSeconds(bool has_previous, int64_t previous_time_us,
                                          int64_t current_time_us) const {
  if (has_previous && current_time_us > previous_time_us) {
    // In uint64: current − previous can exceed INT64_MAX (a clock jump from
    // INT64_MIN to INT64_MAX), which in int64 would be undefined behaviour.
    return static_cast<double>(static_cast<uint64_t>(current_time_us) -
                               static_cast<uint64_t>(previous_time_us)) *
           1e-6;
  }
  return 1.0 / options_.nominal_rate_hz;
}

Eigen::Matrix2d ConstantVelocityModel::Transition(double dt_s) const {
  Eigen::Matrix2d F;
  F << 1.0, dt_s,  // (3) p_k = p_{k−1} + Δt v_{k−1}
      0.0, 1.0;    //     v_k = v_{k−1}
  return F;
}

Eigen::Matrix2d ConstantVelocityModel::ProcessNoise(double dt_s) const {
  const double q = options_.process_noise;
  const double dt2 = dt_s * dt_s;
  const double dt3 = dt2 * dt_s;
  Eigen::Matrix2d Q;
  switch (options_.process_noise_form) {
    case ProcessNoiseForm::kPiecewiseWhiteAcceleration:
      // Q = q [[Δt⁴/4, Δt³/2], [Δt³/2, Δt²]]  (algorithms.md §1.1)
      Q << dt2 * dt2 / 4.0, dt3 / 2.0, dt3 / 2.0, dt2;
      break;
    case ProcessNoiseForm::kContinuousWhiteAcceleration:
      // Q = q [[Δt³/3, Δt²/2], [Δt²/2, Δt]]  (algorithms.md §1.1)
      Q << dt3 / 3.0, dt2 / 2.0, dt2 / 2.0, dt_s;
      break;
  }
  return q * Q;
}

Eigen::Matrix2d ConstantVelocityModel::InitialCovariance(double measurement_variance_m2) const {
  const double velocity_variance =
      options_.initial_velocity_sigma_mps * options_.initial_velocity_sigma_mps;
  return Eigen::Vector2d(measurement_variance_m2, velocity_variance).asDiagonal();
}

}  // namespace mocap::filters
