#include "core/optimise/differential_evolution.h"

#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "Eigen/Cholesky"
#include "Eigen/Eigenvalues"
#include "absl/strings/str_cat.h"

namespace mocap::optimise {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Draws are written out here rather than taken from <random>'s distributions,
// whose sequences differ between standard libraries: with these, a seed gives
// the same run everywhere.

// Uniform in [0, 1): the top 53 bits of one engine output.
double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);  // 2^-53
}

// Uniform integer in [0, n), unbiased (rejects the short last block).
int UniformIndex(std::mt19937_64& rng, int n) {
  const uint64_t bound = static_cast<uint64_t>(n);
  const uint64_t threshold = (0 - bound) % bound;  // 2^64 mod n
  uint64_t draw = rng();
  while (draw < threshold) draw = rng();
  return static_cast<int>(draw % bound);
}

// Uniform index in [0, n) other than a, b and c (n ≥ 4).
int DrawOther(std::mt19937_64& rng, int n, int a, int b, int c) {
  int index = UniformIndex(rng, n);
  while (index == a || index == b || index == c) index = UniformIndex(rng, n);
  return index;
}

// Standard normal by Box–Muller (one of the pair; only initialisation uses it).
double StandardNormal(std::mt19937_64& rng) {
  const double u1 = 1.0 - Uniform01(rng);  // (0, 1], so the log is finite
  const double u2 = Uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
}

double Sanitise(double value) { return std::isnan(value) ? kInfinity : value; }

// L with L Lᵀ = P: Cholesky when P is positive definite, else the symmetric
// square root V·sqrt(max(Λ, 0))·Vᵀ of a (nearly) semi-definite P.
// A non-finite P gives 0: the draws are then χ itself.
Eigen::Matrix3d CovarianceFactor(const Eigen::Matrix3d& covariance) {
  if (!covariance.allFinite()) return Eigen::Matrix3d::Zero();
  Eigen::LLT<Eigen::Matrix3d> llt(covariance);
  if (llt.info() == Eigen::Success) return llt.matrixL();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  const Eigen::Vector3d root = eigen.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return eigen.eigenvectors() * root.asDiagonal() * eigen.eigenvectors().transpose();
}

}  // namespace

absl::Status DifferentialEvolution::Options::Validate() const {
  if (population_size < 4) {
    return absl::InvalidArgumentError(
        absl::StrCat("population_size must be >= 4, got ", population_size));
  }
  if (!(scale_factor > 0.0 && scale_factor <= 2.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("scale_factor F must be in (0, 2], got ", scale_factor));
  }
  if (!(crossover_rate >= 0.0 && crossover_rate <= 1.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("crossover_rate CR must be in [0, 1], got ", crossover_rate));
  }
  if (max_generations < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_generations must be >= 0, got ", max_generations));
  }
  if (!(stall_tolerance >= 0.0 && std::isfinite(stall_tolerance))) {
    return absl::InvalidArgumentError(
        absl::StrCat("stall_tolerance must be finite and >= 0, got ", stall_tolerance));
  }
  if (stall_generations < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("stall_generations must be >= 0, got ", stall_generations));
  }
  if (std::isnan(objective_target)) {
    return absl::InvalidArgumentError("objective_target must not be NaN");
  }
  return absl::OkStatus();
}

absl::StatusOr<DifferentialEvolution> DifferentialEvolution::Create(int dimension,
                                                                    const Options& options) {
  if (dimension < 1) {
    return absl::InvalidArgumentError(absl::StrCat("dimension must be >= 1, got ", dimension));
  }
  if (absl::Status status = options.Validate(); !status.ok()) return status;
  return DifferentialEvolution(dimension, options);
}

DifferentialEvolution::DifferentialEvolution(int dimension, const Options& options)
    : options_(options),
      population_(Eigen::MatrixXd::Zero(dimension, options.population_size)),
      next_(Eigen::MatrixXd::Zero(dimension, options.population_size)),
      cost_(Eigen::VectorXd::Constant(options.population_size, kInfinity)),
      next_cost_(Eigen::VectorXd::Constant(options.population_size, kInfinity)),
      lower_(Eigen::VectorXd::Constant(dimension, -kInfinity)),
      upper_(Eigen::VectorXd::Constant(dimension, kInfinity)),
      best_history_(Eigen::VectorXd::Constant(options.stall_generations + 1, kInfinity)) {
  summary_.best = Eigen::VectorXd::Zero(dimension);
}

void DifferentialEvolution::InitialiseGaussian(const Eigen::Ref<const Eigen::VectorXd>& mean,
                                               absl::Span<const Eigen::Matrix3d> covariances,
                                               std::mt19937_64& rng) {
  assert(mean.size() == dimension());
  assert(3 * static_cast<int>(covariances.size()) == dimension());
  const int blocks = static_cast<int>(covariances.size());
  for (int j = 0; j < blocks; ++j) {
    const Eigen::Matrix3d factor = CovarianceFactor(covariances[j]);  // L_j, L_j L_jᵀ = P_j
    for (int n = 0; n < population_size(); ++n) {
      Eigen::Vector3d xi;
      for (int a = 0; a < 3; ++a) xi[a] = StandardNormal(rng);
      population_.col(n).segment<3>(3 * j) = mean.segment<3>(3 * j) + factor * xi;  // (27)
    }
  }
}

void DifferentialEvolution::InitialiseUniform(const Eigen::Ref<const Eigen::VectorXd>& lower,
                                              const Eigen::Ref<const Eigen::VectorXd>& upper,
                                              std::mt19937_64& rng) {
  assert(lower.size() == dimension() && upper.size() == dimension());
  for (int n = 0; n < population_size(); ++n) {
    for (int j = 0; j < dimension(); ++j) {
      population_(j, n) = lower[j] + Uniform01(rng) * (upper[j] - lower[j]);  // (28)
    }
  }
}

absl::Status DifferentialEvolution::SetBounds(const Eigen::Ref<const Eigen::VectorXd>& lower,
                                              const Eigen::Ref<const Eigen::VectorXd>& upper) {
  if (lower.size() != dimension() || upper.size() != dimension()) {
    return absl::InvalidArgumentError(absl::StrCat("bounds must have length ", dimension(),
                                                   ", got ", lower.size(), " and ", upper.size()));
  }
  for (int j = 0; j < dimension(); ++j) {
    if (std::isnan(lower[j]) || std::isnan(upper[j]) || lower[j] > upper[j]) {
      return absl::InvalidArgumentError(absl::StrCat("bounds component ", j, ": [", lower[j], ", ",
                                                     upper[j], "] is not an interval"));
    }
  }
  lower_ = lower;
  upper_ = upper;
  return absl::OkStatus();
}

void DifferentialEvolution::ClearBounds() {
  lower_.setConstant(-kInfinity);
  upper_.setConstant(kInfinity);
}

double DifferentialEvolution::Repair(int j, double trial, double parent,
                                     std::mt19937_64& rng) const {
  const double lower = lower_[j];
  const double upper = upper_[j];
  if (trial >= lower && trial <= upper) return trial;
  if (options_.bounds_handling == BoundsHandling::kRedrawUniform && std::isfinite(lower) &&
      std::isfinite(upper)) {
    return lower + Uniform01(rng) * (upper - lower);
  }
  // Midpoint between the violated bound and the parent; a parent carried in
  // from outside the box (a new frame's box) could leave it outside, so clamp.
  const double bound = trial < lower ? lower : upper;
  const double midpoint = 0.5 * (bound + parent);
  return midpoint < lower ? lower : (midpoint > upper ? upper : midpoint);
}

const DifferentialEvolution::Summary& DifferentialEvolution::Run(Objective objective,
                                                                 std::mt19937_64& rng) {
  const int np = population_size();
  const int d = dimension();
  const bool bounded = options_.bounds_handling != BoundsHandling::kNone;
  const int window = options_.stall_generations;
  // U_j < CR  ⇔  (32-bit draw) < CR·2^32; CR = 1 gives 2^32, above every draw.
  const uint64_t crossover_threshold =
      static_cast<uint64_t>(options_.crossover_rate * 4294967296.0);

  int evaluations = 0;
  for (int i = 0; i < np; ++i) {
    cost_[i] = Sanitise(objective(population_.col(i)));
    ++evaluations;
  }
  Eigen::Index best_index = 0;
  double best = cost_.minCoeff(&best_index);
  summary_.initial_best_objective = best;
  best_history_[0] = best;

  TerminationReason termination = TerminationReason::kMaxGenerations;
  int generation = 0;
  if (best <= options_.objective_target) termination = TerminationReason::kTargetReached;

  while (termination == TerminationReason::kMaxGenerations &&
         generation < options_.max_generations) {
    for (int i = 0; i < np; ++i) {
      // r1, r2, r3: distinct, and ≠ i.
      const int r1 = DrawOther(rng, np, i, i, i);
      const int r2 = DrawOther(rng, np, i, r1, r1);
      const int r3 = DrawOther(rng, np, i, r1, r2);
      const int j_rand = UniformIndex(rng, d);
      auto trial = next_.col(i);
      const auto parent = population_.col(i);
      uint64_t draw = 0;
      for (int j = 0; j < d; ++j) {
        // Each engine output gives two crossover draws, U_j = 32-bit half / 2^32.
        if ((j & 1) == 0) draw = rng();
        const uint64_t half = (j & 1) == 0 ? (draw & 0xffffffffu) : (draw >> 32);
        if (j == j_rand || half < crossover_threshold) {
          // (22) v = x_r1 + F (x_r2 − x_r3), taken where the crossover picks it.
          double v = population_(j, r1) +
                     options_.scale_factor * (population_(j, r2) - population_(j, r3));
          if (bounded) v = Repair(j, v, parent[j], rng);
          trial[j] = v;
        } else {
          trial[j] = parent[j];
        }
      }
      const double trial_cost = Sanitise(objective(trial));
      ++evaluations;
      if (trial_cost <= cost_[i]) {  // greedy selection, ties go to the trial
        next_cost_[i] = trial_cost;
      } else {
        trial = parent;
        next_cost_[i] = cost_[i];
      }
    }
    population_.swap(next_);  // O(1): swaps the buffers, no copy, no allocation
    cost_.swap(next_cost_);
    ++generation;

    best = cost_.minCoeff(&best_index);
    if (best <= options_.objective_target) {
      termination = TerminationReason::kTargetReached;
    } else if (window > 0) {
      best_history_[generation % (window + 1)] = best;
      // Slot (g − G_stall) mod (G_stall + 1) still holds best[g − G_stall]:
      // generation g + 1 is the next to write it.
      if (generation >= window &&
          best_history_[(generation - window) % (window + 1)] - best <= options_.stall_tolerance) {
        termination = TerminationReason::kStalled;
      }
    }
  }

  summary_.best = population_.col(best_index);
  summary_.best_objective = best;
  summary_.best_index = static_cast<int>(best_index);
  summary_.generations = generation;
  summary_.evaluations = evaluations;
  summary_.termination = termination;
  return summary_;
}

}  // namespace mocap::optimise
