#include "core/optimise/bone_projection.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"

namespace mocap::optimise {
namespace {

// Joints closer than this have no bone direction e_m: the bone is left out.
constexpr double kMinBoneLengthM = 1e-12;
// (P4) Armijo constant and the most step halvings per iteration.
constexpr double kArmijo = 1e-4;
constexpr int kMaxHalvings = 30;
// H + τ JᵀJ tries, τ growing tenfold from the largest precision.
constexpr int kConvexifyTries = 6;

// The inverse of the lower Cholesky factor L of a symmetric 3×3 block
// (A = L Lᵀ, read from its lower triangle); false when a pivot is not > 0
// (A not positive definite, or not finite).
bool InverseCholeskyFactor(const Eigen::Matrix3d& a, Eigen::Matrix3d& inverse) {
  const double pivot0 = a(0, 0);
  if (!(pivot0 > 0.0) || !std::isfinite(pivot0)) return false;
  const double l00 = std::sqrt(pivot0);
  const double l10 = a(1, 0) / l00;
  const double l20 = a(2, 0) / l00;
  const double pivot1 = a(1, 1) - l10 * l10;
  if (!(pivot1 > 0.0) || !std::isfinite(pivot1)) return false;
  const double l11 = std::sqrt(pivot1);
  const double l21 = (a(2, 1) - l20 * l10) / l11;
  const double pivot2 = a(2, 2) - l20 * l20 - l21 * l21;
  if (!(pivot2 > 0.0) || !std::isfinite(pivot2)) return false;
  const double l22 = std::sqrt(pivot2);
  const double i00 = 1.0 / l00;
  const double i11 = 1.0 / l11;
  const double i22 = 1.0 / l22;
  inverse << i00, 0.0, 0.0,        //
      -l10 * i00 * i11, i11, 0.0,  //
      (l10 * l21 - l20 * l11) * i00 * i11 * i22, -l21 * i11 * i22, i22;
  return true;
}

// Symbolic Cholesky of a symmetric pattern (n×n, row-major chars, diagonal
// ignored) eliminated in `order`: per node the nodes after it that its column
// of L reaches, fill included, grouped by node with offsets in begin (n + 1).
void SymbolicCholesky(std::vector<char> pattern, const std::vector<int>& order,
                      std::vector<int>& begin, std::vector<int>& rows) {
  const int n = static_cast<int>(order.size());
  std::vector<int> position(n);
  for (int p = 0; p < n; ++p) position[order[p]] = p;
  std::vector<std::vector<int>> reached(n);
  for (const int k : order) {
    for (int i = 0; i < n; ++i) {
      if (i != k && pattern[static_cast<size_t>(i) * n + k] && position[i] > position[k]) {
        reached[k].push_back(i);
      }
    }
    for (const int i : reached[k]) {
      for (const int l : reached[k]) pattern[static_cast<size_t>(i) * n + l] = 1;
    }
  }
  begin.assign(n + 1, 0);
  rows.clear();
  for (int m = 0; m < n; ++m) {
    begin[m] = static_cast<int>(rows.size());
    rows.insert(rows.end(), reached[m].begin(), reached[m].end());
  }
  begin[n] = static_cast<int>(rows.size());
}

}  // namespace

absl::Status BoneProjection::Options::Validate() const {
  if (!(tolerance_m > 0.0 && std::isfinite(tolerance_m))) {
    return absl::InvalidArgumentError(
        absl::StrCat("tolerance_m must be finite and > 0, got ", tolerance_m));
  }
  if (fast_iterations < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("fast_iterations must be >= 0, got ", fast_iterations));
  }
  if (max_iterations < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_iterations must be >= 1, got ", max_iterations));
  }
  if (compute_constrained_covariance && weighting != Weighting::kCovariance) {
    return absl::InvalidArgumentError("compute_constrained_covariance needs weighting kCovariance");
  }
  return absl::OkStatus();
}

absl::StatusOr<BoneProjection> BoneProjection::Create(const skeleton::Skeleton& skeleton,
                                                      const Options& options) {
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  return BoneProjection(skeleton, options);
}

BoneProjection::BoneProjection(const skeleton::Skeleton& skeleton, const Options& options)
    : options_(options), joint_count_(skeleton.joint_count()) {
  const int bones = skeleton.bone_count();
  const int n = 3 * joint_count_;
  for (const skeleton::Bone& bone : skeleton.bones()) {
    parent_.push_back(bone.parent);
    child_.push_back(bone.child);
  }
  incidence_begin_.assign(joint_count_ + 1, 0);
  for (int j = 0; j < joint_count_; ++j) {
    incidence_begin_[j] = static_cast<int>(incidence_.size());
    for (int m = 0; m < bones; ++m) {
      if (parent_[m] == j) incidence_.push_back({m, +1.0});
      if (child_[m] == j) incidence_.push_back({m, -1.0});
    }
  }
  incidence_begin_[joint_count_] = static_cast<int>(incidence_.size());

  // Elimination orders of both factorisations: every joint after the joints
  // below it (the skeleton's topological order reversed), and every bone after
  // the bones below it (the same order of their child joints), so that
  // neither fills in on a tree.
  const std::vector<int>& parents_first = skeleton.topological_order();
  joint_order_.assign(parents_first.rbegin(), parents_first.rend());
  std::vector<int> bone_of_child(joint_count_, -1);
  for (int m = 0; m < bones; ++m) bone_of_child[child_[m]] = m;
  elimination_order_.clear();
  for (const int j : joint_order_) {
    if (bone_of_child[j] >= 0) elimination_order_.push_back(bone_of_child[j]);
  }
  // A's pattern: bones sharing a joint.
  std::vector<char> bone_pattern(static_cast<size_t>(bones) * bones, 0);
  for (int j = 0; j < joint_count_; ++j) {
    for (int p = incidence_begin_[j]; p < incidence_begin_[j + 1]; ++p) {
      for (int q = incidence_begin_[j]; q < incidence_begin_[j + 1]; ++q) {
        bone_pattern[static_cast<size_t>(incidence_[p].bone) * bones + incidence_[q].bone] = 1;
      }
    }
  }
  SymbolicCholesky(std::move(bone_pattern), elimination_order_, factor_begin_, factor_rows_);
  // H's 3×3 block pattern: joints joined by a bone (on a tree each joint's
  // column of L then reaches its parent only).
  std::vector<char> joint_pattern(static_cast<size_t>(joint_count_) * joint_count_, 0);
  for (int m = 0; m < bones; ++m) {
    joint_pattern[static_cast<size_t>(parent_[m]) * joint_count_ + child_[m]] = 1;
    joint_pattern[static_cast<size_t>(child_[m]) * joint_count_ + parent_[m]] = 1;
  }
  SymbolicCholesky(std::move(joint_pattern), joint_order_, joint_factor_begin_, joint_factor_rows_);
  inverse_factor_.assign(joint_count_, Eigen::Matrix3d::Identity());

  precision_.assign(joint_count_, Eigen::Matrix3d::Identity());
  usable_.assign(joint_count_, 0);
  in_system_.assign(joint_count_, 0);
  estimate_ = Eigen::Matrix3Xd::Zero(3, joint_count_);
  x_ = Eigen::Matrix3Xd::Zero(3, joint_count_);
  trial_ = Eigen::Matrix3Xd::Zero(3, joint_count_);
  direction_ = Eigen::Matrix3Xd::Zero(3, bones);
  length_ = Eigen::VectorXd::Ones(bones);
  violation_ = Eigen::VectorXd::Zero(bones);
  active_.assign(bones, 0);
  multiplier_ = Eigen::VectorXd::Zero(bones);
  new_multiplier_ = Eigen::VectorXd::Zero(bones);
  hessian_ = Eigen::MatrixXd::Identity(n, n);
  solved_jacobian_ = Eigen::MatrixXd::Zero(n, bones);
  schur_ = Eigen::MatrixXd::Identity(bones, bones);
  // Factorised once here (of the identity) so that the LDLT owns its storage
  // and a defined state: a sized but never computed Eigen LDLT leaves its
  // ComputationInfo uninitialised, and copying the projection (a session
  // checkpoint, a copied Refiner) would read it (UBSan: invalid enum load).
  schur_ldlt_.compute(schur_);
  gradient_ = Eigen::VectorXd::Zero(n);
  solved_gradient_ = Eigen::VectorXd::Zero(n);
  step_ = Eigen::VectorXd::Zero(n);
  rhs_ = Eigen::VectorXd::Zero(bones);
  system_ = Eigen::MatrixXd::Identity(bones, bones);
  correction_multiplier_ = Eigen::VectorXd::Zero(bones);
  if (options_.compute_constrained_covariance) {
    gain_rows_ = Eigen::MatrixXd::Zero(bones, n);
    solved_rows_ = Eigen::MatrixXd::Zero(bones, n);
    constrained_covariance_ = Eigen::MatrixXd::Zero(n, n);
  }
}

const Eigen::Matrix3d& BoneProjection::Covariance(absl::Span<const Eigen::Matrix3d> covariances_m2,
                                                  int joint) const {
  return options_.weighting == Weighting::kEqual ? identity_ : covariances_m2[joint];
}

int BoneProjection::ActiveCount() const {
  return static_cast<int>(std::count(active_.begin(), active_.end(), 1));
}

void BoneProjection::PrepareWeights(absl::Span<const Eigen::Matrix3d> covariances_m2) {
  for (int j = 0; j < joint_count_; ++j) {
    usable_[j] = estimate_.col(j).allFinite();
    if (options_.weighting == Weighting::kEqual || !usable_[j]) continue;
    if (!covariances_m2[j].allFinite()) {
      usable_[j] = 0;
      continue;
    }
    // P_j has an LLT (the test Eigen::LLT makes, without its generic kernel).
    Eigen::Matrix3d unused;
    if (!InverseCholeskyFactor(covariances_m2[j], unused)) usable_[j] = 0;
  }
}

void BoneProjection::ComputePrecisions(absl::Span<const Eigen::Matrix3d> covariances_m2) {
  if (options_.weighting == Weighting::kEqual) return;  // W = I, set in the constructor
  for (int j = 0; j < joint_count_; ++j) {
    if (!usable_[j]) continue;
    // W_j = P_j⁻¹; this LLT succeeded in PrepareWeights.
    precision_[j] =
        Eigen::LLT<Eigen::Matrix3d>(covariances_m2[j]).solve(Eigen::Matrix3d::Identity());
  }
}

bool BoneProjection::FactorProjectionSystem() {
  // Right-looking Cholesky over the pattern: column k of L is A's column k
  // (updated by the earlier columns) over √pivot, then the bones it reaches
  // lose its outer product.
  for (const int k : elimination_order_) {
    const double pivot = system_(k, k);
    if (!(pivot > 0.0) || !std::isfinite(pivot)) return false;
    const double root = std::sqrt(pivot);
    system_(k, k) = root;
    const int begin = factor_begin_[k];
    const int end = factor_begin_[k + 1];
    for (int p = begin; p < end; ++p) system_(factor_rows_[p], k) /= root;
    for (int p = begin; p < end; ++p) {
      const int i = factor_rows_[p];
      const double l_ik = system_(i, k);
      for (int q = begin; q < end; ++q) {
        const int l = factor_rows_[q];
        system_(i, l) -= l_ik * system_(l, k);
      }
    }
  }
  return true;
}

void BoneProjection::SolveProjectionSystem(Eigen::Ref<Eigen::VectorXd> rhs) const {
  // L y = rhs forwards in elimination order, then Lᵀ x = y backwards.
  for (const int k : elimination_order_) {
    rhs[k] /= system_(k, k);
    const double y = rhs[k];
    for (int p = factor_begin_[k]; p < factor_begin_[k + 1]; ++p) {
      rhs[factor_rows_[p]] -= system_(factor_rows_[p], k) * y;
    }
  }
  for (auto it = elimination_order_.rbegin(); it != elimination_order_.rend(); ++it) {
    const int k = *it;
    double value = rhs[k];
    for (int p = factor_begin_[k]; p < factor_begin_[k + 1]; ++p) {
      value -= system_(factor_rows_[p], k) * rhs[factor_rows_[p]];
    }
    rhs[k] = value / system_(k, k);
  }
}

double BoneProjection::Linearise(const Eigen::Ref<const Eigen::VectorXd>& reference_m) {
  std::fill(in_system_.begin(), in_system_.end(), 0);
  double worst_m = 0.0;
  for (int m = 0; m < bone_count(); ++m) {
    active_[m] = 0;
    violation_[m] = 0.0;
    const int a = parent_[m];
    const int b = child_[m];
    if (std::isnan(reference_m[m]) || !usable_[a] || !usable_[b]) continue;
    const Eigen::Vector3d difference = x_.col(a) - x_.col(b);
    const double length = difference.norm();
    if (!std::isfinite(length) || length < kMinBoneLengthM) continue;
    length_[m] = length;                      // (P1) ℓ_m
    direction_.col(m) = difference / length;  // (P1) e_m
    violation_[m] = length - reference_m[m];  // c_m(x_k)
    active_[m] = 1;
    in_system_[a] = 1;
    in_system_[b] = 1;
    worst_m = std::max(worst_m, std::abs(violation_[m]));
  }
  return worst_m;
}

void BoneProjection::AssembleHessian(bool with_curvature, double tau) {
  hessian_.setZero();
  for (int j = 0; j < joint_count_; ++j) {
    // Joints outside the system keep a unit block: their step is 0.
    hessian_.block<3, 3>(3 * j, 3 * j) = in_system_[j] ? precision_[j] : identity_;
  }
  for (int m = 0; m < bone_count(); ++m) {
    if (!active_[m]) continue;
    const Eigen::Vector3d e = direction_.col(m);
    const Eigen::Matrix3d along = e * e.transpose();
    Eigen::Matrix3d block = tau * along;  // τ J_mᵀ J_m
    if (with_curvature) {
      block += (multiplier_[m] / length_[m]) * (Eigen::Matrix3d::Identity() - along);  // (P2)
    }
    const int a = 3 * parent_[m];
    const int b = 3 * child_[m];
    hessian_.block<3, 3>(a, a) += block;
    hessian_.block<3, 3>(b, b) += block;
    hessian_.block<3, 3>(a, b) -= block;
    hessian_.block<3, 3>(b, a) -= block;
  }
}

bool BoneProjection::FactorHessian() {
  // Right-looking block Cholesky over the joint tree, H = L Lᵀ with 3×3
  // blocks: L_kk from H_kk (kept as L_kk⁻¹), L_ik = H_ik L_kk⁻ᵀ in H's (i, k)
  // block, then H_il −= L_ik L_lkᵀ for the joints i, l column k reaches.
  for (const int k : joint_order_) {
    Eigen::Matrix3d& inverse = inverse_factor_[k];
    if (!InverseCholeskyFactor(hessian_.block<3, 3>(3 * k, 3 * k), inverse)) return false;
    const int begin = joint_factor_begin_[k];
    const int end = joint_factor_begin_[k + 1];
    for (int p = begin; p < end; ++p) {
      const int i = joint_factor_rows_[p];
      const Eigen::Matrix3d lower = hessian_.block<3, 3>(3 * i, 3 * k) * inverse.transpose();
      hessian_.block<3, 3>(3 * i, 3 * k) = lower;
    }
    for (int p = begin; p < end; ++p) {
      const int i = joint_factor_rows_[p];
      const Eigen::Matrix3d lower = hessian_.block<3, 3>(3 * i, 3 * k);
      for (int q = begin; q < end; ++q) {
        const int l = joint_factor_rows_[q];
        hessian_.block<3, 3>(3 * i, 3 * l).noalias() -=
            lower * hessian_.block<3, 3>(3 * l, 3 * k).transpose();
      }
    }
  }
  return true;
}

void BoneProjection::SolveHessian(Eigen::Ref<Eigen::VectorXd> rhs) const {
  // L y = rhs forwards in joint order, then Lᵀ x = y backwards.
  for (const int k : joint_order_) {
    const Eigen::Vector3d y = inverse_factor_[k] * rhs.segment<3>(3 * k);
    rhs.segment<3>(3 * k) = y;
    for (int p = joint_factor_begin_[k]; p < joint_factor_begin_[k + 1]; ++p) {
      const int i = joint_factor_rows_[p];
      rhs.segment<3>(3 * i).noalias() -= hessian_.block<3, 3>(3 * i, 3 * k) * y;
    }
  }
  for (auto it = joint_order_.rbegin(); it != joint_order_.rend(); ++it) {
    const int k = *it;
    Eigen::Vector3d value = rhs.segment<3>(3 * k);
    for (int p = joint_factor_begin_[k]; p < joint_factor_begin_[k + 1]; ++p) {
      const int i = joint_factor_rows_[p];
      value.noalias() -= hessian_.block<3, 3>(3 * i, 3 * k).transpose() * rhs.segment<3>(3 * i);
    }
    rhs.segment<3>(3 * k).noalias() = inverse_factor_[k].transpose() * value;
  }
}

bool BoneProjection::SolveStep(double tau) {
  for (int j = 0; j < joint_count_; ++j) {
    gradient_.segment<3>(3 * j) =
        in_system_[j] ? Eigen::Vector3d(precision_[j] * (x_.col(j) - estimate_.col(j)))
                      : Eigen::Vector3d::Zero();  // g = W (x_k − x̂)
  }
  // J has two 3-blocks per row (e_mᵀ at a, −e_mᵀ at b): Jᵀ is written
  // straight into H⁻¹ Jᵀ's storage, and every product with J is taken over
  // those two blocks only.
  solved_jacobian_.setZero();
  for (int m = 0; m < bone_count(); ++m) {
    if (!active_[m]) continue;  // a left-out bone's column stays 0
    solved_jacobian_.col(m).segment<3>(3 * parent_[m]) = direction_.col(m);
    solved_jacobian_.col(m).segment<3>(3 * child_[m]) = -direction_.col(m);
    SolveHessian(solved_jacobian_.col(m));  // H⁻¹ Jᵀ
  }
  solved_gradient_ = gradient_;
  SolveHessian(solved_gradient_);  // H⁻¹ g
  // (P3) by the Schur complement: S λ' = c − J H⁻¹ g, Δ = −H⁻¹ (g + Jᵀ λ').
  for (int m = 0; m < bone_count(); ++m) {
    if (!active_[m]) {
      schur_.row(m).setZero();
      schur_(m, m) = 1.0;  // left-out bone: λ_m = 0
      rhs_[m] = 0.0;
      continue;
    }
    const int a = 3 * parent_[m];
    const int b = 3 * child_[m];
    const Eigen::Vector3d e = direction_.col(m);
    schur_.row(m) = e[0] * (solved_jacobian_.row(a) - solved_jacobian_.row(b)) +
                    e[1] * (solved_jacobian_.row(a + 1) - solved_jacobian_.row(b + 1)) +
                    e[2] * (solved_jacobian_.row(a + 2) - solved_jacobian_.row(b + 2));
    rhs_[m] =
        violation_[m] - e.dot(solved_gradient_.segment<3>(a) - solved_gradient_.segment<3>(b));
  }
  schur_ldlt_.compute(schur_);
  new_multiplier_ = schur_ldlt_.solve(rhs_);
  step_ = -solved_gradient_;
  step_.noalias() -= solved_jacobian_ * new_multiplier_;
  // With H + τ JᵀJ the step is the same and λ' = λ⁺ + τ c.
  new_multiplier_ -= tau * violation_;
  return schur_ldlt_.info() == Eigen::Success && step_.allFinite() && new_multiplier_.allFinite();
}

double BoneProjection::Merit(const Eigen::Ref<const Eigen::VectorXd>& reference_m,
                             double rho) const {
  double quadratic = 0.0;
  for (int j = 0; j < joint_count_; ++j) {
    if (!in_system_[j]) continue;
    const Eigen::Vector3d r = trial_.col(j) - estimate_.col(j);
    quadratic += r.dot(precision_[j] * r);
  }
  double violation_sum = 0.0;
  for (int m = 0; m < bone_count(); ++m) {
    if (!active_[m]) continue;
    violation_sum +=
        std::abs((trial_.col(parent_[m]) - trial_.col(child_[m])).norm() - reference_m[m]);
  }
  return 0.5 * quadratic + rho * violation_sum;  // (P4) φ
}

void BoneProjection::AssembleProjectionSystem(absl::Span<const Eigen::Matrix3d> covariances_m2) {
  // A_mn = Σ_j s_m^j s_n^j e_mᵀ V_j e_n over the joints j that bones m and n
  // share (J has two 3-blocks per row, so only neighbours couple).
  system_.setZero();
  for (int j = 0; j < joint_count_; ++j) {
    if (!in_system_[j]) continue;
    const Eigen::Matrix3d& covariance = Covariance(covariances_m2, j);
    for (int p = incidence_begin_[j]; p < incidence_begin_[j + 1]; ++p) {
      const Incidence& first = incidence_[p];
      if (!active_[first.bone]) continue;
      const Eigen::Vector3d weighted = covariance * direction_.col(first.bone);  // V_j e_m
      for (int q = incidence_begin_[j]; q < incidence_begin_[j + 1]; ++q) {
        const Incidence& second = incidence_[q];
        if (!active_[second.bone]) continue;
        system_(second.bone, first.bone) +=
            first.sign * second.sign * direction_.col(second.bone).dot(weighted);
      }
    }
  }
  for (int m = 0; m < bone_count(); ++m) {
    if (!active_[m]) system_(m, m) = 1.0;
  }
}

void BoneProjection::AddSecondOrderCorrection(
    absl::Span<const Eigen::Matrix3d> covariances_m2,
    const Eigen::Ref<const Eigen::VectorXd>& reference_m) {
  AssembleProjectionSystem(covariances_m2);
  for (int m = 0; m < bone_count(); ++m) {
    rhs_[m] = active_[m] ? (trial_.col(parent_[m]) - trial_.col(child_[m])).norm() - reference_m[m]
                         : 0.0;  // c(x_k + Δ)
  }
  if (!FactorProjectionSystem()) return;
  correction_multiplier_ = rhs_;
  SolveProjectionSystem(correction_multiplier_);
  if (!correction_multiplier_.allFinite()) return;
  for (int j = 0; j < joint_count_; ++j) {
    if (!in_system_[j]) continue;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();  // (Jᵀ μ)_j
    for (int p = incidence_begin_[j]; p < incidence_begin_[j + 1]; ++p) {
      const Incidence& incidence = incidence_[p];
      if (active_[incidence.bone]) {
        sum += incidence.sign * correction_multiplier_[incidence.bone] *
               direction_.col(incidence.bone);
      }
    }
    trial_.col(j) -= Covariance(covariances_m2, j) * sum;  // Δ_soc = −V Jᵀ A⁻¹ c(x_k + Δ)
  }
}

bool BoneProjection::FastGaussNewton(absl::Span<const Eigen::Matrix3d> covariances_m2,
                                     const Eigen::Ref<const Eigen::VectorXd>& reference_m,
                                     Summary& summary) {
  double violation_m = summary.initial_violation_m;
  for (int iteration = 0; iteration < options_.fast_iterations; ++iteration) {
    // x_{k+1} = x̂ − V Jᵀ A⁻¹ [c(x_k) + J (x̂ − x_k)],  A = J V Jᵀ (algorithms.md §3.6),
    // or with fast_restoration after the first step x_{k+1} = x_k − V Jᵀ A⁻¹ c(x_k).
    const bool restoring = options_.fast_restoration && iteration > 0;
    AssembleProjectionSystem(covariances_m2);
    for (int m = 0; m < bone_count(); ++m) {
      if (!active_[m]) {
        rhs_[m] = 0.0;
        continue;
      }
      if (restoring) {
        rhs_[m] = violation_[m];  // c(x_k)
        continue;
      }
      const Eigen::Vector3d offset = (estimate_.col(parent_[m]) - x_.col(parent_[m])) -
                                     (estimate_.col(child_[m]) - x_.col(child_[m]));
      rhs_[m] = violation_[m] + direction_.col(m).dot(offset);
    }
    if (!FactorProjectionSystem()) return false;
    correction_multiplier_ = rhs_;
    SolveProjectionSystem(correction_multiplier_);
    if (!correction_multiplier_.allFinite()) return false;
    double step_m = 0.0;
    for (int j = 0; j < joint_count_; ++j) {
      if (!in_system_[j]) continue;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();  // (Jᵀ μ)_j
      for (int p = incidence_begin_[j]; p < incidence_begin_[j + 1]; ++p) {
        const Incidence& incidence = incidence_[p];
        if (active_[incidence.bone]) {
          sum += incidence.sign * correction_multiplier_[incidence.bone] *
                 direction_.col(incidence.bone);
        }
      }
      const Eigen::Vector3d next =
          (restoring ? Eigen::Vector3d(x_.col(j)) : Eigen::Vector3d(estimate_.col(j))) -
          Covariance(covariances_m2, j) * sum;
      step_m = std::max(step_m, (next - x_.col(j)).cwiseAbs().maxCoeff());
      x_.col(j) = next;
    }
    ++summary.iterations;
    ++summary.gauss_newton_steps;
    violation_m = Linearise(reference_m);
    if (restoring && violation_m < options_.tolerance_m) {
      summary.termination = TerminationReason::kFeasible;
      summary.final_violation_m = violation_m;
      return true;
    }
    if (violation_m < options_.tolerance_m && step_m < options_.tolerance_m) {
      summary.termination = TerminationReason::kConverged;
      summary.final_violation_m = violation_m;
      return true;
    }
  }
  if (options_.accept_fast_result && violation_m < options_.accept_violation_m) {
    summary.termination = TerminationReason::kMaxIterations;
    summary.final_violation_m = violation_m;
    return true;
  }
  return false;
}

BoneProjection::Summary BoneProjection::Project(
    const motion::Positions& estimate_m, absl::Span<const Eigen::Matrix3d> covariances_m2,
    const Eigen::Ref<const Eigen::VectorXd>& reference_m, motion::Positions* projected_m) {
  assert(estimate_m.cols() == joint_count_);
  assert(reference_m.size() == bone_count());
  assert(options_.weighting == Weighting::kEqual ||
         static_cast<int>(covariances_m2.size()) == joint_count_);
  estimate_ = estimate_m;  // copied first: projected_m may be estimate_m
  x_ = estimate_;          // x_0 = x̂
  PrepareWeights(covariances_m2);
  multiplier_.setZero();  // λ_0 = 0: the first step is Gauss–Newton

  Summary summary;
  double violation_m = Linearise(reference_m);
  summary.initial_violation_m = violation_m;
  if (ActiveCount() == 0) {
    summary.termination = TerminationReason::kNoConstraints;
  } else if (summary.initial_violation_m >= options_.tolerance_m &&
             FastGaussNewton(covariances_m2, reference_m, summary)) {
    summary.constrained_bones = ActiveCount();
    if (options_.compute_constrained_covariance) ComputeConstrainedCovariance(covariances_m2);
    *projected_m = x_;
    return summary;
  } else {
    // The fast path did not converge: the SQP from x̂, counted on its own.
    if (summary.iterations > 0) {
      x_ = estimate_;
      violation_m = Linearise(reference_m);
      summary.iterations = 0;
      summary.gauss_newton_steps = 0;
    }
    double rho = 0.0;          // (P4) penalty, never decreased
    double last_step_m = 0.0;  // ‖Δ‖∞ of the last accepted step
    while (true) {
      if (violation_m < options_.tolerance_m &&
          (summary.iterations == 0 || last_step_m < options_.tolerance_m)) {
        summary.termination = TerminationReason::kConverged;
        break;
      }
      if (summary.iterations == options_.max_iterations) {
        summary.termination = TerminationReason::kMaxIterations;
        break;
      }
      // (P2): H = W on the first step, W + Σ λ ∇²c after; convexified or
      // Gauss–Newton when not positive definite.
      bool gauss_newton = summary.iterations == 0;
      if (gauss_newton) ComputePrecisions(covariances_m2);  // W, needed from here on
      double tau = 0.0;
      AssembleHessian(!gauss_newton, 0.0);
      bool factored = FactorHessian();  // false: H not positive definite
      if (!factored) {
        double scale = 0.0;
        for (int j = 0; j < joint_count_; ++j) {
          if (in_system_[j]) scale = std::max(scale, precision_[j].diagonal().maxCoeff());
        }
        tau = scale;
        for (int attempt = 0; attempt < kConvexifyTries; ++attempt, tau *= 10.0) {
          AssembleHessian(true, tau);
          factored = FactorHessian();
          if (factored) break;
        }
        if (!factored) {
          gauss_newton = true;
          tau = 0.0;
          AssembleHessian(false, 0.0);
          factored = FactorHessian();  // H = W: positive definite unless not finite
        }
      }
      if (gauss_newton) ++summary.gauss_newton_steps;
      if (!factored || !SolveStep(tau)) {
        summary.termination = TerminationReason::kSingularSystem;
        x_ = estimate_;
        std::fill(active_.begin(), active_.end(), 0);
        violation_m = summary.initial_violation_m;
        break;
      }

      // (P4) line search on φ: full step, then its second-order correction,
      // then halving.
      rho = std::max(rho, 2.0 * new_multiplier_.cwiseAbs().maxCoeff());
      const double violation_sum = violation_.cwiseAbs().sum();
      double quadratic = 0.0;
      for (int j = 0; j < joint_count_; ++j) {
        if (in_system_[j])
          quadratic += (x_.col(j) - estimate_.col(j)).dot(gradient_.segment<3>(3 * j));
      }
      const double merit = 0.5 * quadratic + rho * violation_sum;
      const double slope = std::min(0.0, gradient_.dot(step_) - rho * violation_sum);
      const Eigen::Map<const Eigen::Matrix3Xd> step(step_.data(), 3, joint_count_);
      double alpha = 1.0;
      trial_ = x_ + step;
      bool accepted = Merit(reference_m, rho) <= merit + kArmijo * slope;
      if (!accepted) {
        AddSecondOrderCorrection(covariances_m2, reference_m);
        accepted = Merit(reference_m, rho) <= merit + kArmijo * slope;
      }
      for (int halving = 0; !accepted && halving < kMaxHalvings; ++halving) {
        alpha *= 0.5;
        trial_ = x_ + alpha * step;
        accepted = Merit(reference_m, rho) <= merit + kArmijo * alpha * slope;
      }
      // Not accepted after every halving: take the shortest step tried.
      multiplier_ += alpha * (new_multiplier_ - multiplier_);
      last_step_m = 0.0;
      for (int j = 0; j < joint_count_; ++j) {
        if (in_system_[j]) {
          last_step_m = std::max(last_step_m, (trial_.col(j) - x_.col(j)).cwiseAbs().maxCoeff());
        }
      }
      x_ = trial_;
      ++summary.iterations;
      violation_m = Linearise(reference_m);
    }
  }
  summary.final_violation_m = violation_m;
  summary.constrained_bones = ActiveCount();
  if (options_.compute_constrained_covariance) ComputeConstrainedCovariance(covariances_m2);
  *projected_m = x_;
  return summary;
}

void BoneProjection::ComputeConstrainedCovariance(
    absl::Span<const Eigen::Matrix3d> covariances_m2) {
  // (P5) at the result: A = J P Jᵀ, G = J P, P̃ = P − Gᵀ A⁻¹ G.
  constrained_covariance_.setZero();
  for (int j = 0; j < joint_count_; ++j) {
    constrained_covariance_.block<3, 3>(3 * j, 3 * j) = covariances_m2[j];
  }
  if (ActiveCount() == 0) return;
  AssembleProjectionSystem(covariances_m2);
  gain_rows_.setZero();
  for (int m = 0; m < bone_count(); ++m) {
    if (!active_[m]) continue;
    const int a = parent_[m];
    const int b = child_[m];
    gain_rows_.block<1, 3>(m, 3 * a) = (covariances_m2[a] * direction_.col(m)).transpose();
    gain_rows_.block<1, 3>(m, 3 * b) = -(covariances_m2[b] * direction_.col(m)).transpose();
  }
  if (!FactorProjectionSystem()) return;  // keep P
  solved_rows_ = gain_rows_;
  for (int column = 0; column < solved_rows_.cols(); ++column) {
    SolveProjectionSystem(solved_rows_.col(column));
  }
  if (!solved_rows_.allFinite()) return;  // keep P
  constrained_covariance_.noalias() -= gain_rows_.transpose() * solved_rows_;
}

}  // namespace mocap::optimise
