#include "core/optimise/bone_objective.h"

#include <cmath>
#include <limits>

#include "Eigen/Cholesky"
#include "absl/strings/str_cat.h"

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
  terms_.resize(parent_.size());  // sized once: SetReferenceLengths never allocates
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
    if (!std::isnan(lengths_m[m]))
      terms_[term_count_++] = {3 * parent_[m], 3 * child_[m], lengths_m[m]};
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

namespace {

// ‖x_a − x_b‖² of a term, the candidate's coordinates at x.
inline double SquaredLength(const double* x, int a3, int b3) {
  const double dx = x[a3] - x[b3];
  const double dy = x[a3 + 1] - x[b3 + 1];
  const double dz = x[a3 + 2] - x[b3 + 2];
  return dx * dx + dy * dy + dz * dz;
}

}  // namespace

double BoneObjective::BoneDeviation(const Eigen::Ref<const Eigen::VectorXd>& candidate) const {
  // The hot loop of DE: only the constrained bones (terms_), two square roots
  // at a time (one SIMD instruction), summed in bone order.
  const double* x = candidate.data();
  const Term* term = terms_.data();
  const int count = term_count_;
  double sum_m = 0.0;
  int m = 0;
  for (; m + 1 < count; m += 2) {
    const Term& first = term[m];
    const Term& second = term[m + 1];
    const Eigen::Array2d length =  // (19) L_m = ‖x_a − x_b‖
        Eigen::Array2d(SquaredLength(x, first.parent_offset, first.child_offset),
                       SquaredLength(x, second.parent_offset, second.child_offset))
            .sqrt();
    sum_m += std::abs(length[0] - first.reference_m);  // (23)
    sum_m += std::abs(length[1] - second.reference_m);
  }
  if (m < count) {
    sum_m += std::abs(std::sqrt(SquaredLength(x, term[m].parent_offset, term[m].child_offset)) -
                      term[m].reference_m);
  }
  return sum_m;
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
