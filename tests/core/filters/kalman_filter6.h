// KalmanFilter6: the joint filter of paper.md eq. 1–6 in its full 6-state form
// X = [p; v] ∈ R⁶ with a 3-vector measurement, written with 6×6 matrices.
//
// Test support, not part of mocap_core: the bank never uses it, the per-axis
// filters of core/filters/kalman_filter.h are exactly equivalent
// (algorithms.md §1.1) and need no matrix inverse. It exists so that tests
// can show the equivalence (kalman_filter6_test.cc) and filter reference
// tracks (rts_smoother_test.cc).
//
//   (14) X⁻ = F X̂,   (15) P⁻ = F P Fᵀ + Q_X
//        S  = H P⁻ Hᵀ + R,  K = P⁻ Hᵀ S⁻¹ (by LDLT solve, never an inverse)
//        X̂  = X⁻ + K (Y − H X⁻),   P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ (Joseph form)
//
//   KalmanFilter6 filter(ConstantVelocityModel(options), MeasurementNoise::FromSigma(0.07));
//   KalmanFilter6::State s = filter.Initialize(first_measurement_m);
//   s = filter.Update(filter.Predict(s, dt_s), measurement_m);
#ifndef MOCAP_TESTS_CORE_FILTERS_KALMAN_FILTER6_H_
#define MOCAP_TESTS_CORE_FILTERS_KALMAN_FILTER6_H_

#include "Eigen/Core"
#include "core/filters/constant_velocity_model.h"

namespace mocap::filters {

class KalmanFilter6 final {
 public:
  using Vector6 = Eigen::Matrix<double, 6, 1>;
  using Matrix6 = Eigen::Matrix<double, 6, 6>;

  // Copyable value: X = [px, py, pz, vx, vy, vz] (eq. 2) and its covariance.
  struct State {
    Vector6 x = Vector6::Zero();
    Matrix6 P = Matrix6::Identity();
  };

  KalmanFilter6(const ConstantVelocityModel& model, const MeasurementNoise& noise);

  // (3) F, Q_X (the per-axis blocks ⊗ I3), (6) H and R for a step of dt_s.
  Matrix6 Transition(double dt_s) const;
  Matrix6 ProcessNoise(double dt_s) const;
  static Eigen::Matrix<double, 3, 6> MeasurementMatrix();
  Eigen::Matrix3d MeasurementCovariance() const;

  // p0 = the measurement, v0 = 0, P0 = diag(R, σ_v² I3).
  State Initialize(const Eigen::Vector3d& measurement_m) const;
  State Predict(const State& state, double dt_s) const;
  State Update(const State& predicted, const Eigen::Vector3d& measurement_m) const;

 private:
  ConstantVelocityModel model_;
  MeasurementNoise noise_;
};

}  // namespace mocap::filters

#endif  // MOCAP_TESTS_CORE_FILTERS_KALMAN_FILTER6_H_
