#include "tests/core/filters/kalman_filter6.h"

#include "Eigen/Cholesky"

namespace mocap::filters {
namespace {

// Kronecker product of a 2×2 per-axis block with I3, in the [p; v] ordering.
KalmanFilter6::Matrix6 KroneckerI3(const Eigen::Matrix2d& block) {
  KalmanFilter6::Matrix6 m;
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c)
      m.block<3, 3>(3 * r, 3 * c) = block(r, c) * Eigen::Matrix3d::Identity();
  }
  return m;
}

}  // namespace

KalmanFilter6::KalmanFilter6(const ConstantVelocityModel& model, const MeasurementNoise& noise)
    : model_(model), noise_(noise) {}

KalmanFilter6::Matrix6 KalmanFilter6::Transition(double dt_s) const {
  return KroneckerI3(model_.Transition(dt_s));
}

KalmanFilter6::Matrix6 KalmanFilter6::ProcessNoise(double dt_s) const {
  return KroneckerI3(model_.ProcessNoise(dt_s));
}

Eigen::Matrix<double, 3, 6> KalmanFilter6::MeasurementMatrix() {
  Eigen::Matrix<double, 3, 6> H = Eigen::Matrix<double, 3, 6>::Zero();
  H.leftCols<3>().setIdentity();  // (6) H = [I3 0]
  return H;
}

Eigen::Matrix3d KalmanFilter6::MeasurementCovariance() const {
  return noise_.variances_m2.asDiagonal();
}

KalmanFilter6::State KalmanFilter6::Initialize(const Eigen::Vector3d& measurement_m) const {
  State state;
  state.x.head<3>() = measurement_m;
  state.x.tail<3>().setZero();
  const double velocity_variance =
      model_.options().initial_velocity_sigma_mps * model_.options().initial_velocity_sigma_mps;
  Vector6 diagonal;
  diagonal << noise_.variances_m2, Eigen::Vector3d::Constant(velocity_variance);
  state.P = diagonal.asDiagonal();
  return state;
}

KalmanFilter6::State KalmanFilter6::Predict(const State& state, double dt_s) const {
  const Matrix6 F = Transition(dt_s);
  State predicted;
  predicted.x.noalias() = F * state.x;                                       // (14)
  predicted.P.noalias() = F * state.P * F.transpose() + ProcessNoise(dt_s);  // (15)
  return predicted;
}

KalmanFilter6::State KalmanFilter6::Update(const State& predicted,
                                           const Eigen::Vector3d& measurement_m) const {
  const Eigen::Matrix<double, 3, 6> H = MeasurementMatrix();
  const Eigen::Matrix3d R = MeasurementCovariance();
  const Eigen::Matrix3d S = H * predicted.P * H.transpose() + R;
  // K = P⁻ Hᵀ S⁻¹  ⇔  S Kᵀ = H P⁻ (S and P⁻ symmetric).
  const Eigen::Matrix<double, 6, 3> K = S.ldlt().solve(H * predicted.P).transpose();
  State updated;
  updated.x = predicted.x + K * (measurement_m - H * predicted.x);
  const Matrix6 I_KH = Matrix6::Identity() - K * H;
  updated.P = I_KH * predicted.P * I_KH.transpose() + K * R * K.transpose();
  return updated;
}

}  // namespace mocap::filters
