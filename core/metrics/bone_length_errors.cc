#include "core/metrics/bone_length_errors.h"

#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/metrics/position_errors.h"

namespace mocap::metrics {
namespace {

absl::Status CheckReference(const skeleton::Skeleton& skeleton,
                            const Eigen::VectorXd& reference_m) {
  if (reference_m.size() != skeleton.bone_count() || !reference_m.allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("reference bone lengths: ", reference_m.size(),
                     " values (finite: ", reference_m.allFinite() ? "yes" : "no", ") for the ",
                     skeleton.bone_count(), " bones of skeleton ", skeleton.name()));
  }
  return absl::OkStatus();
}

absl::Status CheckPose(const skeleton::Skeleton& skeleton, int k, const motion::Positions& pose_m) {
  if (pose_m.cols() != skeleton.joint_count()) {
    return absl::InvalidArgumentError(absl::StrCat("estimate frame ", k, " has ", pose_m.cols(),
                                                   " joints, skeleton ", skeleton.name(), " has ",
                                                   skeleton.joint_count()));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<BoneLengthErrors> CompareBoneLengths(const motion::Recording& estimate,
                                                    const Eigen::VectorXd& reference_m) {
  const skeleton::Skeleton& skeleton = estimate.skeleton;
  absl::Status status = CheckReference(skeleton, reference_m);
  if (!status.ok()) return status;
  if (estimate.frame_count() == 0) return absl::InvalidArgumentError("no frames to compare");
  const int frame_count = estimate.frame_count();
  const int bone_count = skeleton.bone_count();
  Eigen::MatrixXd lengths_m(bone_count, frame_count);
  for (int k = 0; k < frame_count; ++k) {
    status = CheckPose(skeleton, k, estimate.frames[k].positions_m);
    if (!status.ok()) return status;
    lengths_m.col(k) = motion::BoneLengths(skeleton, estimate.frames[k].positions_m);
  }
  BoneLengthErrors errors;
  errors.frame_count = frame_count;
  errors.bone_count = bone_count;
  errors.reference_m = reference_m;
  errors.mean_m = lengths_m.rowwise().mean();  // (B1)
  errors.sd_m = ((lengths_m.colwise() - errors.mean_m).rowwise().squaredNorm() / frame_count)
                    .cwiseSqrt();  // (B2)
  const Eigen::MatrixXd error_m = lengths_m.colwise() - reference_m;
  errors.per_bone_rmse_m = (error_m.rowwise().squaredNorm() / frame_count).cwiseSqrt();  // (B3)
  const double mk = static_cast<double>(bone_count) * frame_count;
  errors.rmse_m = bone_count > 0 ? std::sqrt(error_m.squaredNorm() / mk) : 0.0;         // (B3)
  errors.mean_absolute_error_m = bone_count > 0 ? error_m.cwiseAbs().sum() / mk : 0.0;  // (B4)
  errors.mean_sd_m = bone_count > 0 ? errors.sd_m.mean() : 0.0;
  return errors;
}

absl::StatusOr<BoneLengthErrors> CompareBoneLengths(const motion::Recording& estimate,
                                                    const motion::Recording& truth) {
  absl::Status status = CheckComparable(estimate, truth);
  if (!status.ok()) return status;
  return CompareBoneLengths(estimate,
                            motion::BoneLengths(truth.skeleton, truth.frames[0].positions_m));
}

BoneLengthAccumulator::BoneLengthAccumulator(skeleton::Skeleton skeleton,
                                             Eigen::VectorXd reference_m)
    : skeleton_(std::move(skeleton)),
      reference_m_(std::move(reference_m)),
      mean_m_(Eigen::VectorXd::Zero(skeleton_.bone_count())),
      sum_squared_deviation_(Eigen::VectorXd::Zero(skeleton_.bone_count())),
      sum_squared_error_(Eigen::VectorXd::Zero(skeleton_.bone_count())),
      sum_absolute_error_(Eigen::VectorXd::Zero(skeleton_.bone_count())) {}

absl::StatusOr<BoneLengthAccumulator> BoneLengthAccumulator::Create(
    const skeleton::Skeleton& skeleton, const Eigen::VectorXd& reference_m) {
  absl::Status status = CheckReference(skeleton, reference_m);
  if (!status.ok()) return status;
  return BoneLengthAccumulator(skeleton, reference_m);
}

absl::Status BoneLengthAccumulator::Add(const motion::Positions& estimate_m) {
  absl::Status status = CheckPose(skeleton_, frame_count_, estimate_m);
  if (!status.ok()) return status;
  ++frame_count_;
  for (int m = 0; m < skeleton_.bone_count(); ++m) {
    const skeleton::Bone& bone = skeleton_.bones()[m];
    const double length_m = (estimate_m.col(bone.child) - estimate_m.col(bone.parent)).norm();
    // Welford: mean_k = mean_{k−1} + (L − mean_{k−1})/k, M2 += (L − mean_{k−1})(L − mean_k).
    const double before_m = length_m - mean_m_[m];
    mean_m_[m] += before_m / frame_count_;
    sum_squared_deviation_[m] += before_m * (length_m - mean_m_[m]);
    const double error_m = length_m - reference_m_[m];
    sum_squared_error_[m] += error_m * error_m;
    sum_absolute_error_[m] += std::abs(error_m);
  }
  return absl::OkStatus();
}

absl::StatusOr<BoneLengthErrors> BoneLengthAccumulator::Result() const {
  if (frame_count_ == 0) {
    return absl::FailedPreconditionError("BoneLengthAccumulator: no frames added");
  }
  const int bone_count = skeleton_.bone_count();
  BoneLengthErrors errors;
  errors.frame_count = frame_count_;
  errors.bone_count = bone_count;
  errors.reference_m = reference_m_;
  errors.mean_m = mean_m_;                                                   // (B1)
  errors.sd_m = (sum_squared_deviation_ / frame_count_).cwiseSqrt();         // (B2)
  errors.per_bone_rmse_m = (sum_squared_error_ / frame_count_).cwiseSqrt();  // (B3)
  const double mk = static_cast<double>(bone_count) * frame_count_;
  errors.rmse_m = bone_count > 0 ? std::sqrt(sum_squared_error_.sum() / mk) : 0.0;       // (B3)
  errors.mean_absolute_error_m = bone_count > 0 ? sum_absolute_error_.sum() / mk : 0.0;  // (B4)
  errors.mean_sd_m = bone_count > 0 ? errors.sd_m.mean() : 0.0;
  return errors;
}

}  // namespace mocap::metrics
