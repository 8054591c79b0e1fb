// BoneObjective is the paper's per-frame cost of a skeleton candidate: how far
// its bone lengths are from reference lengths, optionally plus how far its
// joints are from the filter's estimate (algorithms.md §3.1).
//
// The candidate X stacks the J joint positions, x_j = X[3j .. 3j+2] (eq. 20,
// D = 3J); a 3×J column-major positions matrix is exactly that vector:
// Eigen::Map<const Eigen::VectorXd>(positions.data(), 3 * J). For bones
// m = (a, b) with reference lengths L̄_m (NaN = unconstrained, left out):
//
//   (19) L_m(X) = ‖x_a − x_b‖
//   (23) S(X)   = Σ_m |L_m(X) − L̄_m|                                  metres
//   (24) FV     = 1/(S + 1)      the paper's fitness, maximised; minimising S is the same
//   §3.1 S'(X)  = S(X) + μ Σ_j (x_j − χ_j)ᵀ P_j⁻¹ (x_j − χ_j)          metres
//
// S alone has no data term: any pose with the right bone lengths is optimal
// (algorithms.md §3.1), so the result then depends on where DE starts. S' with
// μ > 0 pins the pose to the estimate χ with the filter covariances P_j; the
// precisions P_j⁻¹ are computed once per frame by a 3×3 LLT in SetDataTerm.
// Evaluating allocates nothing.
//
//   absl::StatusOr<BoneObjective> objective = BoneObjective::Create(skeleton, {});
//   objective->SetReferenceLengths(reference_m);
//   de.Run(*objective, rng);  // operator() is the DE objective S (or S')
#ifndef MOCAP_CORE_OPTIMISE_BONE_OBJECTIVE_H_
#define MOCAP_CORE_OPTIMISE_BONE_OBJECTIVE_H_

#include <cstdint>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/base/field_visitor.h"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"

namespace mocap::optimise {

class BoneObjective final {
 public:
  struct Options {
    // μ ≥ 0, metres per unit of squared Mahalanobis distance: the weight of the
    // data term in S'. 0 gives the paper's S (eq. 23).
    double data_weight_m = 0.0;

    // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("data_weight_m", data_weight_m);
    }

    // INVALID_ARGUMENT when data_weight_m is negative or not finite.
    absl::Status Validate() const;
  };

  // Copyable and movable. Reference lengths start NaN (every bone
  // unconstrained) and the data term empty. INVALID_ARGUMENT on bad options.
  static absl::StatusOr<BoneObjective> Create(const skeleton::Skeleton& skeleton,
                                              const Options& options);

  int joint_count() const { return joint_count_; }
  int dimension() const { return 3 * joint_count_; }
  int bone_count() const { return static_cast<int>(parent_.size()); }
  const Options& options() const { return options_; }

  // L̄_m per bone in skeleton bone order, metres; NaN leaves the bone out.
  // INVALID_ARGUMENT on a wrong length or a negative or infinite length.
  absl::Status SetReferenceLengths(const Eigen::Ref<const Eigen::VectorXd>& lengths_m);
  const Eigen::VectorXd& reference_lengths_m() const { return reference_m_; }

  // The data term's anchor χ (3×J, metres) and per-joint covariances P_j
  // (m²). A joint whose χ_j is not finite or whose P_j has no LLT (not
  // positive definite) is left out of the data term. INVALID_ARGUMENT on
  // wrong sizes. data_joint_count() says how many joints entered.
  absl::Status SetDataTerm(const motion::Positions& estimate_m,
                           absl::Span<const Eigen::Matrix3d> covariances_m2);
  void ClearDataTerm();
  int data_joint_count() const { return data_joint_count_; }

  // S(X) (eq. 23), or S'(X) when data_weight_m > 0 and a data term is set.
  double operator()(const Eigen::Ref<const Eigen::VectorXd>& candidate) const;
  // The same for every column of `candidates` (D × n) into values (length n):
  // S for 8 candidates at a time where the CPU has AVX-512 (simd_kernels.h),
  // with the same bits as operator() on each. For DifferentialEvolution::RunBatch:
  //   de.RunBatch([&](const auto& c, auto v) { objective.Evaluate(c, v); }, rng);
  void Evaluate(const Eigen::Ref<const Eigen::MatrixXd>& candidates,
                Eigen::Ref<Eigen::VectorXd> values) const;
  // (23) S(X) alone, metres.
  double BoneDeviation(const Eigen::Ref<const Eigen::VectorXd>& candidate) const;
  // Σ_j (x_j − χ_j)ᵀ P_j⁻¹ (x_j − χ_j) over the data-term joints (no μ).
  double DataTerm(const Eigen::Ref<const Eigen::VectorXd>& candidate) const;

  // (24) FV = 1/(S + 1).
  static double FitnessValue(double objective) { return 1.0 / (objective + 1.0); }

 private:
  BoneObjective(const skeleton::Skeleton& skeleton, const Options& options);

  Options options_;
  int joint_count_ = 0;
  std::vector<int> parent_;      // per bone: joint a
  std::vector<int> child_;       // per bone: joint b
  Eigen::VectorXd reference_m_;  // per bone: L̄_m, NaN = left out
  // The bones with a finite L̄_m, in bone order, as the evaluation reads them
  // (internal::BoneTerms): the offsets 3a, 3b of their joints' x coordinates
  // and L̄_m. Sized once to bone_count() rounded up to 8 and zero past
  // term_count_, so SetReferenceLengths never allocates.
  std::vector<int32_t> term_parent_offset_;
  std::vector<int32_t> term_child_offset_;
  std::vector<double> term_reference_m_;
  int term_count_ = 0;
  motion::Positions anchor_m_;              // χ, 3×J
  std::vector<Eigen::Matrix3d> precision_;  // P_j⁻¹ per joint
  std::vector<char> in_data_term_;          // per joint: 1 when χ_j, P_j⁻¹ are usable
  int data_joint_count_ = 0;
};

}  // namespace mocap::optimise

#endif  // MOCAP_CORE_OPTIMISE_BONE_OBJECTIVE_H_
