#include "core/metrics/position_errors.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace mocap::metrics {
namespace {

absl::Status CheckFrame(const char* which, int k, const motion::Positions& positions_m,
                        int joint_count) {
  if (positions_m.cols() != joint_count) {
    return absl::InvalidArgumentError(absl::StrCat(which, " frame ", k, " has ", positions_m.cols(),
                                                   " joints, expected ", joint_count));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckComparable(const motion::Recording& estimate, const motion::Recording& truth) {
  const skeleton::Skeleton& a = estimate.skeleton;
  const skeleton::Skeleton& b = truth.skeleton;
  if (a.name() != b.name() || a.joint_names() != b.joint_names() || a.parents() != b.parents()) {
    return absl::InvalidArgumentError(absl::StrCat("estimate skeleton '", a.name(), "' (",
                                                   a.joint_count(), " joints) is not the truth's '",
                                                   b.name(), "' (", b.joint_count(), " joints)"));
  }
  if (estimate.frame_count() != truth.frame_count()) {
    return absl::InvalidArgumentError(absl::StrCat("estimate has ", estimate.frame_count(),
                                                   " frames, truth ", truth.frame_count()));
  }
  if (truth.frame_count() == 0) return absl::InvalidArgumentError("no frames to compare");
  for (int k = 0; k < truth.frame_count(); ++k) {
    absl::Status status =
        CheckFrame("estimate", k, estimate.frames[k].positions_m, a.joint_count());
    if (!status.ok()) return status;
    status = CheckFrame("truth", k, truth.frames[k].positions_m, b.joint_count());
    if (!status.ok()) return status;
  }
  return absl::OkStatus();
}

absl::StatusOr<PositionErrors> ComparePositions(const motion::Recording& estimate,
                                                const motion::Recording& truth) {
  absl::Status status = CheckComparable(estimate, truth);
  if (!status.ok()) return status;
  const int joint_count = truth.skeleton.joint_count();
  const int frame_count = truth.frame_count();
  Eigen::ArrayXd sum_squared_m2 = Eigen::ArrayXd::Zero(joint_count);
  Eigen::ArrayXd sum_distance_m = Eigen::ArrayXd::Zero(joint_count);
  for (int k = 0; k < frame_count; ++k) {
    const Eigen::ArrayXd squared_m2 =
        (estimate.frames[k].positions_m - truth.frames[k].positions_m).colwise().squaredNorm();
    sum_squared_m2 += squared_m2;
    sum_distance_m += squared_m2.sqrt();
  }
  PositionErrors errors;
  errors.frame_count = frame_count;
  errors.joint_count = joint_count;
  const double jk = static_cast<double>(joint_count) * frame_count;
  errors.per_coordinate_rmse_m = std::sqrt(sum_squared_m2.sum() / (3.0 * jk));       // (M1)
  errors.rms_3d_m = std::sqrt(sum_squared_m2.sum() / jk);                            // (M2)
  errors.mpjpe_m = sum_distance_m.sum() / jk;                                        // (M3)
  errors.per_joint_rmse_m = (sum_squared_m2 / (3.0 * frame_count)).sqrt().matrix();  // (M4)
  errors.per_joint_mpjpe_m = (sum_distance_m / frame_count).matrix();                // (M4)
  return errors;
}

PositionErrorAccumulator::PositionErrorAccumulator(int joint_count)
    : joint_count_(joint_count),
      sum_squared_m2_(Eigen::VectorXd::Zero(joint_count)),
      sum_distance_m_(Eigen::VectorXd::Zero(joint_count)) {}

absl::Status PositionErrorAccumulator::Add(const motion::Positions& estimate_m,
                                           const motion::Positions& truth_m) {
  absl::Status status = CheckFrame("estimate", frame_count_, estimate_m, joint_count_);
  if (!status.ok()) return status;
  status = CheckFrame("truth", frame_count_, truth_m, joint_count_);
  if (!status.ok()) return status;
  for (int j = 0; j < joint_count_; ++j) {
    const double squared_m2 = (estimate_m.col(j) - truth_m.col(j)).squaredNorm();
    sum_squared_m2_[j] += squared_m2;
    sum_distance_m_[j] += std::sqrt(squared_m2);
  }
  ++frame_count_;
  return absl::OkStatus();
}

absl::StatusOr<PositionErrors> PositionErrorAccumulator::Result() const {
  if (frame_count_ == 0) {
    return absl::FailedPreconditionError("PositionErrorAccumulator: no frames added");
  }
  PositionErrors errors;
  errors.frame_count = frame_count_;
  errors.joint_count = joint_count_;
  const double jk = static_cast<double>(joint_count_) * frame_count_;
  const double total_squared_m2 = sum_squared_m2_.sum();
  errors.per_coordinate_rmse_m = std::sqrt(total_squared_m2 / (3.0 * jk));  // (M1)
  errors.rms_3d_m = std::sqrt(total_squared_m2 / jk);                       // (M2)
  errors.mpjpe_m = sum_distance_m_.sum() / jk;                              // (M3)
  errors.per_joint_rmse_m.resize(joint_count_);
  errors.per_joint_mpjpe_m.resize(joint_count_);
  for (int j = 0; j < joint_count_; ++j) {  // (M4)
    errors.per_joint_rmse_m[j] = std::sqrt(sum_squared_m2_[j] / (3.0 * frame_count_));
    errors.per_joint_mpjpe_m[j] = sum_distance_m_[j] / frame_count_;
  }
  return errors;
}

}  // namespace mocap::metrics
