// DifferentialEvolution is the classic DE/rand/1/bin minimiser of Storn and
// Price (1997) over a box-free or box-bounded R^D, with a population that the
// caller may carry from one problem to the next (the paper's TKF-DE carries it
// from frame to frame).
//
// Per generation, for every target x_i (i = 1..NP), with r1, r2, r3 distinct
// and ≠ i drawn uniformly from the population (algorithms.md §3.2):
//
//   (22) v   = x_r1 + F·(x_r2 − x_r3)          mutation, the canonical difference
//                                               form: the paper's printed sum
//                                               C_n3 + F·(C_n1 + C_n2) is a typo
//        u_j = v_j if (U_j < CR or j = j_rand) else x_i,j      binomial crossover
//        x_i ← u if f(u) ≤ f(x_i)                              greedy selection
//
// Generations are "deferred" as in Storn's reference code: every trial of a
// generation is built from the previous generation and each replaces its
// target, if no worse, only once the whole generation is judged. Every draw
// comes from the caller's seeded std::mt19937_64 (no <random> distributions),
// so a seed gives the same run with any standard library; how the draws are
// made is written in differential_evolution.cc ("The draw scheme").
// The population size, F and CR are fixed (no dithering, no adaptation).
// The minimised objective f is any callable; the paper maximises the fitness
// FV = 1/(S + 1) (eq. 24), which is strictly decreasing in S ≥ 0, so
// minimising S selects exactly the same members as maximising FV.
//
// Stopping (eq. 25 read as algorithms.md §3.4): stop when the best objective
// has improved by no more than η over G_stall consecutive generations, or at
// the generation cap. η is measured on f (for f = S, in metres); an
// improvement ΔS changes FV by ΔS/((S+1)(S'+1)), the same to first order near
// S = 0.
//
// No heap allocation after Create: the population and the trial buffer
// (D × NP each, every column on a cache line: aligned_columns.h) and every
// buffer Run needs are sized once. Run itself
// allocates nothing when the objective does not (tested with
// EIGEN_RUNTIME_NO_MALLOC).
//
//   absl::StatusOr<DifferentialEvolution> de = DifferentialEvolution::Create(/*dimension=*/3, {});
//   de->InitialiseUniform(Eigen::Vector3d::Constant(-5), Eigen::Vector3d::Constant(5), rng);
//   const DifferentialEvolution::Summary& s = de->Run([](const auto& x) { return x.squaredNorm();
//   }, rng);
#ifndef MOCAP_CORE_OPTIMISE_DIFFERENTIAL_EVOLUTION_H_
#define MOCAP_CORE_OPTIMISE_DIFFERENTIAL_EVOLUTION_H_

#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "Eigen/Core"
#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/base/field_visitor.h"
#include "core/optimise/aligned_columns.h"

namespace mocap::optimise {

// What to do with a trial component that leaves the box set by SetBounds.
enum class BoundsHandling {
  kNone,              // no bounds: trial vectors may go anywhere
  kRedrawUniform,     // re-draw the component uniformly inside [lower, upper] (scipy)
  kMidpointToParent,  // (bound + parent component)/2, the JADE / L-SHADE rule
};

class DifferentialEvolution final {
 public:
  // The minimised objective: one candidate (a population column, length D) to
  // a value; NaN counts as +∞ (never selected).
  using Objective = absl::FunctionRef<double(const Eigen::Ref<const Eigen::VectorXd>&)>;
  // The same objective over many candidates at once: values[c] = f(column c
  // of candidates) for every column (NaN counts as +∞). Run hands it the
  // whole population, then each generation's trials in blocks of up to 32,
  // so an objective that is cheaper per candidate in bulk
  // (BoneObjective::Evaluate) pays off.
  using BatchObjective = absl::FunctionRef<void(const Eigen::Ref<const Eigen::MatrixXd>& candidates,
                                                Eigen::Ref<Eigen::VectorXd> values)>;

  struct Options {
    int population_size = 50;     // NP, members (≥ 4: the target and r1, r2, r3 differ)
    double scale_factor = 0.5;    // F in (0, 2], mutation step on the difference vector
    double crossover_rate = 0.9;  // CR in [0, 1], chance a component comes from the mutant
    int max_generations = 200;    // generation cap (≥ 0; 0 only evaluates the population)
    double stall_tolerance = 0.0;  // η ≥ 0, in the objective's unit: a stall is an improvement ≤ η
    int stall_generations = 20;  // G_stall ≥ 0, window of the stall test; 0 disables it
    // Stop as soon as the best objective is ≤ this value; −∞ disables the test.
    double objective_target = -std::numeric_limits<double>::infinity();
    BoundsHandling bounds_handling = BoundsHandling::kNone;  // see SetBounds

    // Every field once, in the checkpoint binding's order (core/base/field_visitor.h).
    template <class V>
    void VisitFields(V& v) {
      v("population_size", population_size);
      v("scale_factor", scale_factor);
      v("crossover_rate", crossover_rate);
      v("max_generations", max_generations);
      v("stall_tolerance", stall_tolerance);
      v("stall_generations", stall_generations);
      v("objective_target", objective_target);
      v("bounds_handling", bounds_handling);
    }

    // INVALID_ARGUMENT naming the first field out of its range.
    absl::Status Validate() const;
  };

  enum class TerminationReason {
    kStalled,         // generations ≥ G_stall and best[g − G_stall] − best[g] ≤ η
    kMaxGenerations,  // generations == max_generations
    kTargetReached,   // best objective ≤ objective_target
  };

  struct Summary {
    Eigen::VectorXd best;  // the best member after the run, length D
    double best_objective = std::numeric_limits<double>::infinity();          // f(best)
    double initial_best_objective = std::numeric_limits<double>::infinity();  // before generation 1
    int best_index = -1;  // its column in population()
    int generations = 0;  // generations run
    int evaluations = 0;  // objective calls, NP + NP·generations
    TerminationReason termination = TerminationReason::kMaxGenerations;
  };

  // Copyable and movable: copying duplicates the population (a checkpoint).
  // INVALID_ARGUMENT when dimension < 1 or the options are invalid.
  static absl::StatusOr<DifferentialEvolution> Create(int dimension, const Options& options);

  int dimension() const { return population_.rows(); }
  int population_size() const { return population_.cols(); }
  const Options& options() const { return options_; }

  // The population, one member per column (D × NP; the columns are spaced
  // by AlignedColumns::stride(), not D). Write into it to start Run from
  // members of your own, e.g. the last frame's population.
  AlignedColumns::ConstView population() const { return population_.matrix(); }
  Eigen::Ref<Eigen::MatrixXd> mutable_population() {
    AlignedColumns::View view = population_.matrix();
    return view;
  }

  // (27) TKF_G-DE: every member drawn joint by joint, block j (rows 3j..3j+2)
  // x_j = χ_j + L_j ξ with L_j L_jᵀ = P_j (3×3 Cholesky; a positive
  // semi-definite P_j falls back to its symmetric square root, a non-finite
  // one to L_j = 0) and ξ ~ N(0, I3). mean has length D = 3·covariances.size().
  void InitialiseGaussian(const Eigen::Ref<const Eigen::VectorXd>& mean,
                          absl::Span<const Eigen::Matrix3d> covariances, std::mt19937_64& rng);

  // (21), (28) TKF_U-DE: every component uniform in [lower_j, upper_j].
  void InitialiseUniform(const Eigen::Ref<const Eigen::VectorXd>& lower,
                         const Eigen::Ref<const Eigen::VectorXd>& upper, std::mt19937_64& rng);

  // The box that bounds_handling enforces on trial vectors (length D,
  // lower ≤ upper, ±∞ allowed: an infinite side is never violated; a re-draw
  // against a half-infinite box uses the midpoint rule). INVALID_ARGUMENT on a
  // wrong length, NaN or lower > upper; the old box is kept then.
  absl::Status SetBounds(const Eigen::Ref<const Eigen::VectorXd>& lower,
                         const Eigen::Ref<const Eigen::VectorXd>& upper);
  void ClearBounds();

  // Evaluates the whole population, then runs generations until a stopping
  // test holds. Every draw comes from an engine seeded by four outputs of rng. The returned summary
  // lives in this object until the next Run (copy it to keep it; the copy allocates).
  const Summary& Run(Objective objective, std::mt19937_64& rng);
  // Run with a batch objective: the same draws and the same result as Run
  // with the equivalent one-candidate objective.
  const Summary& RunBatch(BatchObjective objective, std::mt19937_64& rng);
  const Summary& summary() const { return summary_; }

 private:
  DifferentialEvolution(int dimension, const Options& options);

  Options options_;
  AlignedColumns population_;   // D × NP, current generation
  AlignedColumns trials_;       // D × NP: the generation's winning trials, packed, then a block's
  Eigen::VectorXd cost_;        // NP, f of each current member
  Eigen::VectorXd trial_cost_;  // NP, f of each column of trials_
  std::vector<int> trial_target_;  // NP, the member each winning trial replaces
  Eigen::VectorXd lower_;          // D, box for bounds_handling
  Eigen::VectorXd upper_;          // D
  Eigen::VectorXd best_history_;   // G_stall + 1, ring buffer of the best objective per generation
  // P(K ≤ k)·2^64, K ~ Binomial(width, 1 − CR) parent components in a block
  // of the crossover: [0] blocks of min(D, 64), [1] the last block (D mod 64).
  uint64_t keep_cdf_[2][65] = {};
  uint8_t keep_guide_[2][256] = {};  // where the search of keep_cdf_ starts, by a draw's top byte
  Summary summary_;
};

}  // namespace mocap::optimise

#endif  // MOCAP_CORE_OPTIMISE_DIFFERENTIAL_EVOLUTION_H_
