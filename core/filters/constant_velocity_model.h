// ConstantVelocityModel: the kinematic model every filter of this folder runs
// per joint (paper.md §3.1, eq. 1–6), and MeasurementNoise, the per-axis
// variance of a position measurement.
//
// The state of one joint is X = [p; v] ∈ R⁶ (eq. 2), p in metres, v in m/s:
//
//   (3)  X_k = F X_{k−1} + w_k,  F = [[I3, Δt·I3], [0, I3]],  w_k ~ N(0, Q)
//   (5)  Y_k = H X_k + u_k,      H = [I3 0],                  u_k ~ N(0, R)
//
// with R = diag(σx², σy², σz²). Q is white-noise acceleration, in one of two
// discretisations (algorithms.md §1.1), per axis, ⊗ I3:
//
//   kPiecewiseWhiteAcceleration (default): the acceleration is constant over
//     each step and N(0, q), q in m²/s⁴ (FilterPy Q_discrete_white_noise):
//       Q = q · [[Δt⁴/4, Δt³/2], [Δt³/2, Δt²]]
//   kContinuousWhiteAcceleration: the acceleration is continuous white noise
//     of power spectral density q, in m²/s³:
//       Q = q · [[Δt³/3, Δt²/2], [Δt²/2, Δt]]
//
// The piecewise form is the default because the toy results of
// algorithms.md §1.5 (q = 50) were obtained with it.
//
// Because F, Q, H and R are axis-separable, the 6-state joint filter is
// exactly three independent 2-state [p, v] filters with a scalar measurement
// each (algorithms.md §1.1): Transition() and ProcessNoise() return the 2×2
// per-axis blocks. Δt comes from capture timestamps; the nominal rate is only
// the fallback for the first frame and for a Δt ≤ 0.
//
//   ConstantVelocityModel model(ConstantVelocityModel::Options{});
//   const double dt_s = model.StepSeconds(/*has_previous=*/true, 0, 33333);  // 0.033333
//   Eigen::Matrix2d F = model.Transition(dt_s), Q = model.ProcessNoise(dt_s);
#ifndef MOCAP_CORE_FILTERS_CONSTANT_VELOCITY_MODEL_H_
#define MOCAP_CORE_FILTERS_CONSTANT_VELOCITY_MODEL_H_

#include <cstdint>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "core/base/field_visitor.h"

namespace mocap::filters {

// How the white-noise acceleration is discretised over one step (see above).
enum class ProcessNoiseForm {
  kPiecewiseWhiteAcceleration,   // q = variance of the per-step acceleration, m²/s⁴
  kContinuousWhiteAcceleration,  // q = power spectral density of the acceleration, m²/s³
};

// Per-axis measurement noise of a joint position: R = diag(variances_m2).
// Build it with FromSigmas / FromSigma rather than from bare variances.
struct MeasurementNoise {
  Eigen::Vector3d variances_m2 = Eigen::Vector3d::Constant(0.07 * 0.07);  // σx², σy², σz², m²

  // Standard deviations per axis x, y, z, metres.
  static MeasurementNoise FromSigmas(const Eigen::Vector3d& sigmas_m);
  // The same standard deviation on every axis, metres.
  static MeasurementNoise FromSigma(double sigma_m);

  Eigen::Vector3d sigmas_m() const { return variances_m2.cwiseSqrt(); }
  // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
  template <class V>
  void VisitFields(V& v) {
    v("variances_m2", variances_m2);
  }

  // Every variance finite and > 0 (INVALID_ARGUMENT otherwise).
  absl::Status Validate() const;
};

class ConstantVelocityModel final {
 public:
  // Copyable value type.
  struct Options {
    // q: intensity of the white-noise acceleration; unit set by process_noise_form
    // (m²/s⁴ piecewise, m²/s³ continuous). 50 m²/s⁴ ≈ (7 m/s²)² per step.
    double process_noise = 50.0;
    // Discretisation of Q; the other form is kept as an option.
    ProcessNoiseForm process_noise_form = ProcessNoiseForm::kPiecewiseWhiteAcceleration;
    // Frame rate assumed when timestamps cannot give Δt (first frame, Δt ≤ 0), Hz.
    double nominal_rate_hz = 30.0;
    // Standard deviation of the initial velocity (v0 = 0), m/s: P0 = diag(σ², this²).
    double initial_velocity_sigma_mps = 2.0;

    // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("process_noise", process_noise);
      v("process_noise_form", process_noise_form);
      v("nominal_rate_hz", nominal_rate_hz);
      v("initial_velocity_sigma_mps", initial_velocity_sigma_mps);
    }

    absl::Status Validate() const;
  };

  // options must satisfy Validate() (asserted).
  explicit ConstantVelocityModel(const Options& options);

  const Options& options() const { return options_; }

  // Δt from two capture times: (current − previous)·1e-6 s when has_previous
  // and positive, else 1/nominal_rate_hz.
  double StepSeconds(bool has_previous, int64_t previous_time_us, int64_t current_time_us) const;

  // (3) Per-axis transition [[1, Δt], [0, 1]].
  Eigen::Matrix2d Transition(double dt_s) const;
  // (1) Per-axis process noise Q for a step of dt_s (see the forms above).
  Eigen::Matrix2d ProcessNoise(double dt_s) const;
  // Per-axis initial covariance diag(variance_m2, σ_v²) for a joint
  // initialised at a measurement of that variance (algorithms.md §1.5 item 5).
  Eigen::Matrix2d InitialCovariance(double measurement_variance_m2) const;

 private:
  Options options_;
};

}  // namespace mocap::filters

#endif  // MOCAP_CORE_FILTERS_CONSTANT_VELOCITY_MODEL_H_
