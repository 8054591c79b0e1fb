#include "core/optimise/bone_objective.h"

#include <cassert>
#include <cmath>
#include <limits>

#include "Eigen/Cholesky"
#include "absl/strings/str_cat.h"
#include "core/optimise/simd_kernels.h"

namespace mocap::optimise {

absl::Status BoneObjective::Options::Validate() const {
  if (!(data_weight_m >= 0.0 && std::isfinite(data_weight_m))) {
    return absl::InvalidArgumentError(
        absl::StrCat("data_weight_m must be finite and >= 0, got ", data_weight_m));
  }
  return absl::OkStatus();
}

absl::StatusOr<BoneObjective> BoneObjective::Create(const skeleton::Skeleton& skeleton,
                                                    const Options& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  return BoneObjective(skeleton, options);
}

BoneObjective::BoneObjective(const skeleton::Skeleton& skeleton, const Options& options)
    : options_(options),
      joint_count_(skeleton.joint_count()),
      reference_m_(Eigen::VectorXd::Constant(skeleton.bone_count(),
                                             std::numeric_limits<double>::quiet_NaN())),
      anchor_m_(motion::Positions::Zero(3, skeleton.joint_count())),
      precision_(skeleton.joint_count(), Eigen::Matrix3d::Zero()),
      in_data_term_(skeleton.joint_count(), 0) {
  for (const skeleton::Bone& bone : skeleton.bones()) {
    parent_.push_back(bone.parent);
    child_.push_back(bone.child);
  }
  // Sized once (SetReferenceLengths never allocates), padded to whole groups of 8.
  const size_t padded = (parent_.size() + 7) / 8 * 8;
  term_parent_offset_.assign(padded, 0);
  term_child_offset_.assign(padded, 0);
  term_reference_m_.assign(padded, 0.0);
}

absl::Status BoneObjective::SetReferenceLengths(
    const Eigen::Ref<const Eigen::VectorXd>& lengths_m) {
  if (lengths_m.size() != bone_count()) {
    return absl::InvalidArgumentError(
        absl::StrCat("expected ", bone_count(), " reference lengths, got ", lengths_m.size()));
  }
  for (int m = 0; m < bone_count(); ++m) {
    if (!std::isnan(lengths_m[m]) && !(lengths_m[m] >= 0.0 && std::isfinite(lengths_m[m]))) {
      return absl::InvalidArgumentError(
          absl::StrCat("reference length of bone ", m, " must be >= 0 or NaN, got ", lengths_m[m]));
    }
  }
  reference_m_ = lengths_m;
  term_count_ = 0;
  for (int m = 0; m < bone_count(); ++m) {
    if (std::isnan(lengths_m[m])) continue;
    term_parent_offset_[term_count_] = 3 * parent_[m];
    term_child_offset_[term_count_] = 3 * child_[m];
    term_reference_m_[term_count_] = lengths_m[m];
    ++term_count_;
  }
  for (size_t t = term_count_; t < term_reference_m_.size(); ++t) {  // zero terms add 0
    term_parent_offset_[t] = 0;
    term_child_offset_[t] = 0;
    term_reference_m_[t] = 0.0;
  }
  return absl::OkStatus();
}

absl::Status BoneObjective::SetDataTerm(const motion::Positions& estimate_m,
                                        absl::Span<const Eigen::Matrix3d> covariances_m2) {
  if (estimate_m.cols() != joint_count_ ||
      static_cast<int>(covariances_m2.size()) != joint_count_) {
    return absl::InvalidArgumentError(
        absl::StrCat("data term needs ", joint_count_, " joints, got ", estimate_m.cols(),
                     " positions and ", covariances_m2.size(), " covariances"));
  }
  anchor_m_ = estimate_m;
  data_joint_count_ = 0;
  for (int j = 0; j < joint_count_; ++j) {
    in_data_term_[j] = 0;
    if (!estimate_m.col(j).allFinite() || !covariances_m2[j].allFinite()) continue;
    const Eigen::LLT<Eigen::Matrix3d> llt(covariances_m2[j]);
    if (llt.info() != Eigen::Success) continue;
    // P_j⁻¹ once per frame from the LLT, so the loop only multiplies.
    precision_[j] = llt.solve(Eigen::Matrix3d::Identity());
    in_data_term_[j] = 1;
    ++data_joint_count_;
  }
  return absl::OkStatus();
}

void BoneObjective::ClearDataTerm() {
  for (char& in : in_data_term_) in = 0;
  data_joint_count_ = 0;
}

double BoneObjective::BoneDeviation(const Eigen::Ref<const Eigen::VectorXd>& candidate) const {
  // The hot loop of DE, over the constrained bones only (simd_kernels.h: the
  // same bits with or without AVX-512).
  return internal::BestBoneDeviation()(candidate.data(),
                                       {term_parent_offset_.data(), term_child_offset_.data(),
                                        term_reference_m_.data(), term_count_});
}

void BoneObjective::Evaluate(const Eigen::Ref<const Eigen::MatrixXd>& candidates,
                             Eigen::Ref<Eigen::VectorXd> values) const {
  assert(candidates.rows() == dimension() && values.size() == candidates.cols());
  internal::BestBoneDeviationBatch()({candidates.data(), static_cast<int>(candidates.outerStride()),
                                      static_cast<int>(candidates.cols()), dimension()},
                                     {term_parent_offset_.data(), term_child_offset_.data(),
                                      term_reference_m_.data(), term_count_},
                                     values.data());
  if (options_.data_weight_m == 0.0 || data_joint_count_ == 0) return;  // (23) S
  for (Eigen::Index c = 0; c < candidates.cols(); ++c) {                // §3.1 S'
    values[c] += options_.data_weight_m * DataTerm(candidates.col(c));
  }
}

double BoneObjective::DataTerm(const Eigen::Ref<const Eigen::VectorXd>& candidate) const {
  double sum = 0.0;
  for (int j = 0; j < joint_count_; ++j) {
    if (!in_data_term_[j]) continue;
    const Eigen::Vector3d residual = candidate.segment<3>(3 * j) - anchor_m_.col(j);
    sum += residual.dot(precision_[j] * residual);  // (x_j − χ_j)ᵀ P_j⁻¹ (x_j − χ_j)
  }
  return sum;
}

double BoneObjective::operator()(const Eigen::Ref<const Eigen::VectorXd>& candidate) const {
  const double deviation_m = BoneDeviation(candidate);
  if (options_.data_weight_m == 0.0 || data_joint_count_ == 0) return deviation_m;  // (23) S
  return deviation_m + options_.data_weight_m * DataTerm(candidate);                // §3.1 S'
}

}  // namespace mocap::optimise
