// BoneProjection moves a pose to the nearest pose with the reference bone
// lengths, nearest in the metric of the filter's covariances: the
// deterministic alternative to DE of algorithms.md §3.6.
//
// With the stacked estimate x̂ ∈ R^{3J}, weight W = blockdiag(P_j⁻¹) (or W = I,
// the equal-weight variant) and one constraint per bone m = (a, b):
//
//   min_x ½ (x − x̂)ᵀ W (x − x̂)   s.t.   c_m(x) = ‖x_a − x_b‖ − L̄_m = 0
//
// solved by sequential quadratic programming from x_0 = x̂, λ_0 = 0:
//
//   (P1) ℓ_m = ‖x_a − x_b‖,  e_m = (x_a − x_b)/ℓ_m,
//        J rows ∂c_m/∂x_a = e_mᵀ, ∂c_m/∂x_b = −e_mᵀ
//   (P2) H = W + Σ_m λ_m ∇²c_m,  ∇²c_m = (I − e_m e_mᵀ)/ℓ_m
//        on the (a,a) and (b,b) blocks and −(I − e_m e_mᵀ)/ℓ_m on (a,b), (b,a)
//   (P3) [H Jᵀ; J 0] [Δ; λ⁺] = −[W (x_k − x̂); c(x_k)],
//        by the Schur complement S = J H⁻¹ Jᵀ (M×M LDLT), H⁻¹ by a block
//        Cholesky of H (below)
//
// With H = W, (P3) is exactly the Gauss–Newton step of algorithms.md §3.6,
//   x_{k+1} = x̂ − W⁻¹ J_kᵀ (J_k W⁻¹ J_kᵀ)⁻¹ [c(x_k) + J_k (x̂ − x_k)],
// and so is the first step here (λ_0 = 0). That iteration alone ignores the
// constraints' curvature and, measured on noisy cmu21 poses (3 cm noise),
// cycles without converging about half the time, even with W = I. Hence the
// curvature term of (P2) from the second step on, and two safeguards:
//   * H not positive definite: H + τ JᵀJ (the same Δ, with λ⁺ shifted by τ c;
//     positive definite when H is on the constraints' tangent space), else H = W;
//   * (P4) a backtracking line search on φ(x) = ½ (x − x̂)ᵀ W (x − x̂) + ρ ‖c(x)‖₁,
//     ρ ≥ 2 ‖λ⁺‖∞, after trying the full step and its second-order correction
//     Δ_soc = −W⁻¹ Jᵀ (J W⁻¹ Jᵀ)⁻¹ c(x_k + Δ) (against the Maratos effect).
// Fast path first: up to fast_iterations plain Gauss–Newton steps of §3.6 on
// the M×M system A = J V Jᵀ (V = W⁻¹: no 3J×3J factorisation, and W itself
// is formed only if the SQP runs); a pose near the constraint set (the
// streaming case, where the previous frame was projected) converges there in
// 2–4 steps. Otherwise the SQP starts from x̂. It stops when ‖c‖∞ < tolerance_m
// and the last step moved no coordinate by tolerance_m or more (or at once,
// when x̂ already has the lengths), or after max_iterations. Optionally, the
// covariance of the constrained estimate (Simon's estimate projection):
//
//   (P5) P̃ = P − P Jᵀ (J P Jᵀ)⁻¹ J P,   J at the result
//
// Both systems are sparse along the skeleton's tree, and both are factorised
// as L Lᵀ without fill-in:
//   * A couples two bones only when they share a joint. Eliminating each bone
//     after the bones below it (children before parents), the bones it still reaches
//     all meet at its upper joint and couple already: O(Σ_m deg_m²), not O(M³).
//   * H is 3×3 blocks: W is block-diagonal per joint (H = W on the
//     Gauss–Newton steps), and each bone's curvature and τ JᵀJ terms couple
//     only its two joints. Eliminating each joint after its children, block k
//     reaches its parent joint only.
// The orders (the skeleton's topological order reversed) and the patterns
// (symbolic) are computed once in Create. A pivot that is not > 0 means the
// matrix is not positive definite: for A a failed solve (as a singular
// system), for H the SQP's convexification test.
//
// A bone is left out (unconstrained) when its reference is NaN, when one of
// its joints is not finite (a missing joint, which stays as it came) or has a
// covariance without LLT (kCovariance), or when its joints coincide. Precisions
// P_j⁻¹ come from a 3×3 LLT once per Project that runs the SQP. Left-out bones
// keep a unit row so the systems keep their size: the workspace is sized once
// per skeleton in Create and Project allocates nothing.
//
//   absl::StatusOr<BoneProjection> projection = BoneProjection::Create(skeleton, {});
//   BoneProjection::Summary s = projection->Project(estimate_m, covariances_m2, reference_m,
//   &refined_m);
//   // s.termination == kConverged: every constrained bone within tolerance_m of L̄_m
#ifndef MOCAP_CORE_OPTIMISE_BONE_PROJECTION_H_
#define MOCAP_CORE_OPTIMISE_BONE_PROJECTION_H_

#include <vector>

#include "Eigen/Cholesky"
#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/base/field_visitor.h"
#include "core/motion/motion.h"
#include "core/skeleton/skeleton.h"

namespace mocap::optimise {

class BoneProjection final {
 public:
  enum class Weighting {
    kCovariance,  // W = blockdiag(P_j⁻¹): joints with larger covariance move more
    kEqual,       // W = I: every joint weighs the same; covariances are not read
  };

  struct Options {
    Weighting weighting = Weighting::kCovariance;  // the metric of "nearest"
    // > 0, metres: converged when every |c_m| < tolerance_m and the last step
    // moved no coordinate by as much.
    double tolerance_m = 1e-6;
    int max_iterations = 50;  // ≥ 1, SQP steps (P3) at most; typically 3–10
    int fast_iterations = 8;  // ≥ 0, Gauss–Newton steps of the fast path; 0 = SQP only
    // Keep the fast path's last iterate when it has not converged but every
    // |c_m| < accept_violation_m (an approximate projection; termination
    // kMaxIterations), instead of running the exact SQP: for streaming, where
    // the next frame goes on from it.
    bool accept_fast_result = false;
    double accept_violation_m = 0.005;  // > 0, metres
    // Fast path after its first (Gauss–Newton) step: Newton steps on the
    // constraints alone, x_{k+1} = x_k − V Jᵀ (J V Jᵀ)⁻¹ c(x_k), which converge
    // quadratically onto the bone lengths at a point within second order (in
    // the first step's violation) of the optimum; termination kFeasible.
    bool fast_restoration = false;
    // Also compute P̃ (P5); needs kCovariance (W = I has no covariance to constrain).
    bool compute_constrained_covariance = false;

    // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("weighting", weighting);
      v("tolerance_m", tolerance_m);
      v("max_iterations", max_iterations);
      v("fast_iterations", fast_iterations);
      v("accept_fast_result", accept_fast_result);
      v("accept_violation_m", accept_violation_m);
      v("fast_restoration", fast_restoration);
      v("compute_constrained_covariance", compute_constrained_covariance);
    }

    // INVALID_ARGUMENT naming the first bad field.
    absl::Status Validate() const;
  };

  enum class TerminationReason {
    kConverged,       // ‖c(x)‖∞ < tolerance_m and the last step's ‖Δ‖∞ < tolerance_m
    kFeasible,        // fast_restoration: ‖c(x)‖∞ < tolerance_m, near (not at) the optimum
    kMaxIterations,   // max_iterations steps taken without converging
    kNoConstraints,   // no bone constrained (all NaN, missing or degenerate): x = x̂
    kSingularSystem,  // (P3) gave a non-finite step: x = x̂
  };

  // Plain values: returning it allocates nothing.
  struct Summary {
    int iterations = 0;                // steps (P3) taken
    int gauss_newton_steps = 0;        // of which with H = W (the first, and fallbacks)
    int constrained_bones = 0;         // bones in the system at the result
    double initial_violation_m = 0.0;  // ‖c(x̂)‖∞
    double final_violation_m = 0.0;    // ‖c(x)‖∞ at the result
    TerminationReason termination = TerminationReason::kNoConstraints;
  };

  // Copyable and movable. INVALID_ARGUMENT on bad options.
  static absl::StatusOr<BoneProjection> Create(const skeleton::Skeleton& skeleton,
                                               const Options& options);

  int joint_count() const { return joint_count_; }
  int bone_count() const { return static_cast<int>(parent_.size()); }
  const Options& options() const { return options_; }

  // Projects estimate_m (3×J, metres) onto the bone lengths reference_m (one
  // per bone in skeleton bone order, NaN = unconstrained) and writes the
  // result to *projected_m (resized to 3×J if needed; it may be estimate_m
  // itself). covariances_m2 holds P_j per joint (m²) for kCovariance and may
  // be empty for kEqual. Sizes are the caller's contract (asserted).
  Summary Project(const motion::Positions& estimate_m,
                  absl::Span<const Eigen::Matrix3d> covariances_m2,
                  const Eigen::Ref<const Eigen::VectorXd>& reference_m,
                  motion::Positions* projected_m);

  // (P5) P̃ of the last Project with compute_constrained_covariance, 3J × 3J
  // (m²), joint j in rows/columns 3j..3j+2; equal to blockdiag(P_j) when the
  // projection ended with kNoConstraints or kSingularSystem.
  const Eigen::MatrixXd& constrained_covariance() const { return constrained_covariance_; }
  Eigen::Matrix3d ConstrainedJointCovariance(int joint) const {
    return constrained_covariance_.block<3, 3>(3 * joint, 3 * joint);
  }

 private:
  BoneProjection(const skeleton::Skeleton& skeleton, const Options& options);

  // Bones incident to one joint: (bone, sign of ∂c/∂x_joint).
  struct Incidence {
    int bone;
    double sign;  // +1 at the bone's parent joint a, −1 at its child b
  };

  // Which joints may take part (finite, P_j with an LLT).
  void PrepareWeights(absl::Span<const Eigen::Matrix3d> covariances_m2);
  // (P1) at x_: fills direction_, length_, violation_, active_, in_system_;
  // returns ‖c‖∞ over the constrained bones (0 when none).
  double Linearise(const Eigen::Ref<const Eigen::VectorXd>& reference_m);
  // (P2) into hessian_, plus τ JᵀJ.
  void AssembleHessian(bool with_curvature, double tau);
  // H = L Lᵀ in place in hessian_ (3×3 blocks over the joint tree, the
  // diagonal blocks' L_kk⁻¹ in inverse_factor_); false when H is not
  // positive definite (a pivot not > 0, or not finite).
  bool FactorHessian();
  // H⁻¹ rhs in place (n), with the factor of FactorHessian.
  void SolveHessian(Eigen::Ref<Eigen::VectorXd> rhs) const;
  // (P3) one step into step_, new_multiplier_ (H factorised); false when not finite.
  bool SolveStep(double tau);
  // (P4) φ at trial_.
  double Merit(const Eigen::Ref<const Eigen::VectorXd>& reference_m, double rho) const;
  // Δ_soc for trial_ (added to it): −V Jᵀ (J V Jᵀ)⁻¹ c(trial_), J at x_.
  // The fast path; true when it converged (x_ is the result, summary filled).
  // Also fills summary on an accepted approximate result (accept_fast_result).
  bool FastGaussNewton(absl::Span<const Eigen::Matrix3d> covariances_m2,
                       const Eigen::Ref<const Eigen::VectorXd>& reference_m, Summary& summary);
  void AddSecondOrderCorrection(absl::Span<const Eigen::Matrix3d> covariances_m2,
                                const Eigen::Ref<const Eigen::VectorXd>& reference_m);
  // A = J V Jᵀ (V_j = P_j or I) into system_, unit rows for left-out bones.
  void AssembleProjectionSystem(absl::Span<const Eigen::Matrix3d> covariances_m2);
  // A = L Lᵀ in place in system_ (L on and below the diagonal in elimination
  // order); false when a pivot is not > 0 (A not positive definite or not finite).
  bool FactorProjectionSystem();
  // A⁻¹ rhs in place, with the factor of FactorProjectionSystem.
  void SolveProjectionSystem(Eigen::Ref<Eigen::VectorXd> rhs) const;
  // W_j = P_j⁻¹ of the usable joints (kCovariance), for the SQP only.
  void ComputePrecisions(absl::Span<const Eigen::Matrix3d> covariances_m2);
  const Eigen::Matrix3d& Covariance(absl::Span<const Eigen::Matrix3d> covariances_m2,
                                    int joint) const;
  void ComputeConstrainedCovariance(absl::Span<const Eigen::Matrix3d> covariances_m2);
  int ActiveCount() const;

  Options options_;
  int joint_count_ = 0;
  std::vector<int> parent_;           // per bone: joint a
  std::vector<int> child_;            // per bone: joint b
  std::vector<int> incidence_begin_;  // per joint + 1: offsets into incidence_
  std::vector<Incidence> incidence_;  // bones per joint, grouped by joint
  Eigen::Matrix3d identity_ = Eigen::Matrix3d::Identity();
  // Sparse Cholesky of A: bones in elimination order, and per bone the bones
  // eliminated after it that its column of L reaches (factor_begin_ offsets).
  std::vector<int> elimination_order_;  // M
  std::vector<int> factor_begin_;       // M + 1, indexed by bone
  std::vector<int> factor_rows_;        // later neighbours, grouped by bone
  // The same for H's 3×3 blocks over the joints (joint_factor_begin_ by joint).
  std::vector<int> joint_order_;         // J
  std::vector<int> joint_factor_begin_;  // J + 1
  std::vector<int> joint_factor_rows_;   // later neighbours, grouped by joint

  // Workspace, sized in the constructor (n = 3J, M bones).
  std::vector<Eigen::Matrix3d> precision_;       // W_j (kCovariance: formed for the SQP only)
  std::vector<char> usable_;                     // per joint: finite estimate (and P_j has an LLT)
  std::vector<char> in_system_;                  // per joint: touched by a constrained bone
  Eigen::Matrix3Xd estimate_;                    // x̂, 3×J
  Eigen::Matrix3Xd x_;                           // x_k, 3×J
  Eigen::Matrix3Xd trial_;                       // x_k + αΔ, 3×J
  Eigen::Matrix3Xd direction_;                   // e_m, 3×M
  Eigen::VectorXd length_;                       // ℓ_m, M
  Eigen::VectorXd violation_;                    // c_m(x_k), M
  std::vector<char> active_;                     // per bone: constrained
  Eigen::VectorXd multiplier_;                   // λ_k, M
  Eigen::VectorXd new_multiplier_;               // λ⁺, M
  Eigen::MatrixXd hessian_;                      // H, n×n, then its block factor L
  std::vector<Eigen::Matrix3d> inverse_factor_;  // L_kk⁻¹ per joint
  Eigen::MatrixXd solved_jacobian_;              // H⁻¹ Jᵀ, n×M
  Eigen::MatrixXd schur_;                        // S = J H⁻¹ Jᵀ, M×M
  Eigen::LDLT<Eigen::MatrixXd> schur_ldlt_;
  Eigen::VectorXd gradient_;                // g = W (x_k − x̂), n
  Eigen::VectorXd solved_gradient_;         // H⁻¹ g, n
  Eigen::VectorXd step_;                    // Δ, n
  Eigen::VectorXd rhs_;                     // M
  Eigen::MatrixXd system_;                  // A = J V Jᵀ, M×M, then its factor L
  Eigen::VectorXd correction_multiplier_;   // M
  Eigen::MatrixXd gain_rows_;               // G = J P, M × n (P5)
  Eigen::MatrixXd solved_rows_;             // A⁻¹ G, M × n (P5)
  Eigen::MatrixXd constrained_covariance_;  // P̃, n × n (P5)
};

}  // namespace mocap::optimise

#endif  // MOCAP_CORE_OPTIMISE_BONE_PROJECTION_H_
