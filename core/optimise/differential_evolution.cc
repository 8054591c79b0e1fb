#include "core/optimise/differential_evolution.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>  // std::swap

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "Eigen/Cholesky"
#include "Eigen/Eigenvalues"
#include "absl/strings/str_cat.h"

namespace mocap::optimise {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// Draws are written out here rather than taken from <random>'s distributions,
// whose sequences differ between standard libraries: with these, a seed gives
// the same run everywhere. The engine is the caller's std::mt19937_64; one of
// its outputs costs more than everything done with it (and a branch that
// mispredicts half the time), so the loop spends as few outputs as the
// distributions allow: 32-bit halves where 32 bits suffice, several indices
// from one output, and the crossover of a whole trial from a few outputs.

__extension__ using Uint128 = unsigned __int128;  // GCC and Clang; __extension__ for -Wpedantic

// Uniform in [0, 1): the top 53 bits of one engine output.
double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);  // 2^-53
}

// 32-bit draws, both halves of every 64-bit engine output (low half first).
class HalfDraws {
 public:
  explicit HalfDraws(std::mt19937_64& rng) : rng_(rng) {}

  std::mt19937_64& engine() { return rng_; }

  uint32_t Next() {
    if (has_high_) {
      has_high_ = false;
      return high_;
    }
    const uint64_t draw = rng_();
    high_ = static_cast<uint32_t>(draw >> 32);
    has_high_ = true;
    return static_cast<uint32_t>(draw);
  }

  // Uniform in [0, 1) on the grid 2^-32.
  double Uniform01() { return static_cast<double>(Next()) * (1.0 / 4294967296.0); }

  // Uniform in [0, n) for 1 ≤ n < 2^32, unbiased: Lemire's multiply-shift,
  // ⌊U·n / 2^32⌋, rejecting the 2^32 mod n low products that would favour
  // some results (rare: the test runs only when the low half is < n).
  uint32_t Below(uint32_t n) {
    uint64_t product = static_cast<uint64_t>(Next()) * n;
    if (static_cast<uint32_t>(product) < n) {
      const uint32_t threshold = (0u - n) % n;  // 2^32 mod n
      while (static_cast<uint32_t>(product) < threshold) {
        product = static_cast<uint64_t>(Next()) * n;
      }
    }
    return static_cast<uint32_t>(product >> 32);
  }

 private:
  std::mt19937_64& rng_;
  uint32_t high_ = 0;
  bool has_high_ = false;
};

// The three distinct indices r1, r2, r3 ≠ i of a trial, and j_rand, drawn
// uniformly: r1 over the n − 1 indices ≠ i, r2 over the n − 2 left, r3 over
// the n − 3 left (every ordered triple equally likely, no rejection), j_rand
// in [0, d). A draw x in [0, n − k) maps to the x-th index not excluded by
// stepping over the k excluded ones in increasing order.
class IndexDraws {
 public:
  IndexDraws(int np, int d)
      : bound_{static_cast<uint64_t>(np - 1), static_cast<uint64_t>(np - 2),
               static_cast<uint64_t>(np - 3), static_cast<uint64_t>(d)} {
    Uint128 product = 1;
    for (uint64_t b : bound_) product *= b;  // each < 2^31: no overflow of 128 bits
    batched_ = product <= (static_cast<Uint128>(1) << 64);
    if (batched_ && product < (static_cast<Uint128>(1) << 64)) {
      const auto p = static_cast<uint64_t>(product);
      threshold_ = (0 - p) % p;  // 2^64 mod P
    }
  }

  void Draw(HalfDraws& draws, int i, int& r1, int& r2, int& r3, int& j_rand) const {
    uint64_t x[4];
    if (batched_) {
      // All four from one output when P = Π bound ≤ 2^64 (Brackett-Rozinsky
      // and Lemire's batched multiply-shift): x·bound[0] = x_0·2^64 + l_0,
      // l_0·bound[1] = x_1·2^64 + l_1, ... are the mixed-radix digits of
      // ⌊x·P / 2^64⌋, and rejecting l_3 = x·P mod 2^64 below 2^64 mod P
      // (probability < P/2^64, about 3e-9 for NP = 945, D = 63) makes that
      // uniform on [0, P).
      uint64_t low;
      do {
        low = draws.engine()();
        for (int k = 0; k < 4; ++k) {
          const Uint128 m = static_cast<Uint128>(low) * bound_[k];
          x[k] = static_cast<uint64_t>(m >> 64);
          low = static_cast<uint64_t>(m);
        }
      } while (low < threshold_);
    } else {
      for (int k = 0; k < 4; ++k) x[k] = draws.Below(static_cast<uint32_t>(bound_[k]));
    }
    r1 = static_cast<int>(x[0]);
    r1 += r1 >= i;
    int a = i < r1 ? i : r1;  // a < b: the excluded pair, sorted
    int b = i < r1 ? r1 : i;
    r2 = static_cast<int>(x[1]);
    r2 += r2 >= a;
    r2 += r2 >= b;
    int c = r2;  // sort {a, b, r2} into a < b < c
    if (c < b) std::swap(b, c);
    if (b < a) std::swap(a, b);
    r3 = static_cast<int>(x[2]);
    r3 += r3 >= a;
    r3 += r3 >= b;
    r3 += r3 >= c;
    j_rand = static_cast<int>(x[3]);
  }

 private:
  uint64_t bound_[4];
  uint64_t threshold_ = 0;  // 2^64 mod P (0 when P = 2^64)
  bool batched_ = false;
};

// cdf[k] = P(K ≤ k)·2^64 for K ~ Binomial(width, 1 − CR), k = 0..width
// (the last saturated to 2^64 − 1).
void FillKeepCdf(double crossover_rate, int width, uint64_t* cdf) {
  const double q = 1.0 - crossover_rate;  // a component's chance to come from the parent
  double log_choose = 0.0;  // log C(width, k), by C(n, k) = C(n, k − 1)·(n − k + 1)/k
  double cumulative = 0.0;
  for (int k = 0; k <= width; ++k) {
    if (k > 0) log_choose += std::log(static_cast<double>(width - k + 1) / k);
    double pmf;
    if (q <= 0.0) {
      pmf = k == 0 ? 1.0 : 0.0;
    } else if (q >= 1.0) {
      pmf = k == width ? 1.0 : 0.0;
    } else {
      pmf = std::exp(log_choose + k * std::log(q) + (width - k) * std::log1p(-q));
    }
    cumulative += pmf;
    cdf[k] = cumulative >= 1.0 || k == width
                 ? ~uint64_t{0}
                 : static_cast<uint64_t>(cumulative * 18446744073709551616.0);  // ·2^64
  }
}

// The binomial crossover of one block of `width` ≤ 64 components as a bit
// mask (bit k = 1: component k comes from the mutant), each bit independently
// 1 with probability CR. Drawn as the number K of parent components, K ~
// Binomial(width, 1 − CR) by its CDF (FillKeepCdf) against one 64-bit output,
// then which K (or, when fewer, which width − K mutant components) by Floyd's
// sampling of a uniform subset. Every mask with K parent components then has
// probability P(K)/C(width, K) = (1 − CR)^K CR^(width − K), the product of
// independent Bernoulli(CR) draws, from about two engine outputs per block
// (one 32-bit draw per component would take width/2).
uint64_t CrossoverMask(const uint64_t* cdf, int width, std::mt19937_64& rng) {
  const uint64_t all = width == 64 ? ~uint64_t{0} : (uint64_t{1} << width) - 1;
  // K = the least k with x < cdf[k] (small when CR is high).
  const uint64_t x = rng();
  int keep = 0;
  while (keep < width && x >= cdf[keep]) ++keep;
  // Floyd: a uniform m-subset of [0, width) from digits t_j uniform in
  // [0, j], j = width − m .. width − 1 (the subset is the smaller side, so
  // m ≤ 32). Ten digits (each bound ≤ 64) come from one engine output by
  // the batched multiply-shift (see IndexDraws), their product P ≤ 2^60.
  const bool choose_kept = 2 * keep <= width;
  const int m = choose_kept ? keep : width - keep;
  uint64_t subset = 0;
  for (int first = width - m; first < width;) {
    const int end = std::min(width, first + 10);
    for (;;) {
      uint64_t low = rng();
      uint64_t product = 1;
      uint64_t trial_subset = subset;
      for (int j = first; j < end; ++j) {
        const auto bound = static_cast<uint64_t>(j + 1);
        const Uint128 m128 = static_cast<Uint128>(low) * bound;
        low = static_cast<uint64_t>(m128);
        product *= bound;
        const uint64_t pick = uint64_t{1} << static_cast<uint64_t>(m128 >> 64);  // t_j
        trial_subset |= (trial_subset & pick) != 0 ? uint64_t{1} << j : pick;
      }
      // 2^64 mod P < P: only a low part below P can be rejected.
      if (low >= product || low >= (0 - product) % product) {
        subset = trial_subset;
        break;
      }
    }
    first = end;
  }
  return choose_kept ? all & ~subset : subset;
}

// Standard normals by Marsaglia's polar method, both of each pair
// (initialisation only): (u, v) uniform in the unit disc from the two 32-bit
// halves of one output (21 % rejected), z = u·√(−2 ln s / s), s = u² + v².
class Normals {
 public:
  explicit Normals(std::mt19937_64& rng) : rng_(rng) {}

  double Next() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      const uint64_t draw = rng_();
      // Odd multiples of 2^-32 in (−1, 1): symmetric, never exactly 0.
      u = (static_cast<double>(static_cast<uint32_t>(draw)) + 0.5) * (1.0 / 2147483648.0) - 1.0;
      v = (static_cast<double>(draw >> 32) + 0.5) * (1.0 / 2147483648.0) - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0);
    const double scale = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * scale;
    has_spare_ = true;
    return u * scale;
  }

 private:
  std::mt19937_64& rng_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// A mutant component v that left [lower, upper] (or is NaN), replaced by the
// rule of `handling`; a redraw uses 32 bits (a grid of 2^-32 of the box).
double RepairOutside(BoundsHandling handling, bool box_finite, double lower, double upper, double v,
                     double parent, HalfDraws& draws) {
  if (handling == BoundsHandling::kRedrawUniform &&
      (box_finite || (std::isfinite(lower) && std::isfinite(upper)))) {
    return lower + draws.Uniform01() * (upper - lower);
  }
  // Midpoint between the violated bound and the parent; a parent carried in
  // from outside the box (a new frame's box) could leave it outside, so clamp.
  const double bound = v < lower ? lower : upper;
  const double midpoint = 0.5 * (bound + parent);
  return midpoint < lower ? lower : (midpoint > upper ? upper : midpoint);
}

// The columns and box one trial is built from.
struct TrialInputs {
  const Eigen::MatrixXd& population;  // D × NP, the previous generation
  const double* lower;                // D, the box (bounded trials only)
  const double* upper;
  BoundsHandling handling;
  bool box_finite;           // every side of the box finite
  double scale_factor;       // F
  const uint64_t* full_cdf;  // FillKeepCdf of the blocks of 64 components
  const uint64_t* last_cdf;  // and of the last block when it is shorter
  const IndexDraws& indices;
};

// One trial u of target i (eq. 22, binomial crossover) into `trial`, with the
// mutant components that left the box repaired.
//
// Branch-free per component: the mutant v everywhere, blended with the parent
// by the crossover mask, and the in-box test as a bit mask; only the mutant
// components outside the box (a few per trial) are visited. A branch per
// component on a random outcome would mispredict at every tenth component.
template <bool kBounded>
void BuildTrial(const TrialInputs& in, int i, HalfDraws& draws, double* trial) {
  const auto d = static_cast<int>(in.population.rows());
  int r1, r2, r3, j_rand;
  in.indices.Draw(draws, i, r1, r2, r3, j_rand);
  const double f = in.scale_factor;
  const double* x1 = in.population.col(r1).data();
  const double* x2 = in.population.col(r2).data();
  const double* x3 = in.population.col(r3).data();
  const double* parent = in.population.col(i).data();
  // Components in blocks of 64, one crossover mask per block.
  for (int base = 0; base < d; base += 64) {
    const int width = d - base < 64 ? d - base : 64;
    const uint64_t all = width == 64 ? ~uint64_t{0} : (uint64_t{1} << width) - 1;
    uint64_t take = CrossoverMask(width == 64 ? in.full_cdf : in.last_cdf, width, draws.engine());
    if (j_rand >= base && j_rand < base + width) take |= uint64_t{1} << (j_rand - base);
    const double* a = x1 + base;
    const double* b = x2 + base;
    const double* c = x3 + base;
    const double* p = parent + base;
    const double* lower = in.lower + base;
    const double* upper = in.upper + base;
    double* u = trial + base;
    uint64_t inside = 0;  // bit k: the mutant's component k is in the box
    int k = 0;
#if defined(__SSE2__)
    const __m128d scale = _mm_set1_pd(f);
    for (; k + 1 < width; k += 2) {
      // (22) v = x_r1 + F (x_r2 − x_r3), two components at a time.
      const __m128d v =
          _mm_add_pd(_mm_loadu_pd(a + k),
                     _mm_mul_pd(scale, _mm_sub_pd(_mm_loadu_pd(b + k), _mm_loadu_pd(c + k))));
      _mm_storeu_pd(u + k, v);
      if constexpr (kBounded) {
        // NaN fails both comparisons: repaired like an out-of-box component.
        const __m128d in_box = _mm_and_pd(_mm_cmpge_pd(v, _mm_loadu_pd(lower + k)),
                                          _mm_cmple_pd(v, _mm_loadu_pd(upper + k)));
        inside |= static_cast<uint64_t>(_mm_movemask_pd(in_box)) << k;
      }
    }
#endif
    for (; k < width; ++k) {
      const double v = a[k] + f * (b[k] - c[k]);  // (22)
      u[k] = v;
      if constexpr (kBounded) {
        inside |= static_cast<uint64_t>((v >= lower[k]) & (v <= upper[k])) << k;
      }
    }
    // The parent's components where the crossover keeps them (about
    // (1 − CR)·D), then the mutant's that left the box (a few per trial).
    for (uint64_t kept = ~take & all; kept != 0; kept &= kept - 1) {
      const int m = __builtin_ctzll(kept);
      u[m] = p[m];
    }
    if constexpr (kBounded) {
      for (uint64_t outside = ~inside & take; outside != 0; outside &= outside - 1) {
        const int m = __builtin_ctzll(outside);
        u[m] = RepairOutside(in.handling, in.box_finite, lower[m], upper[m], u[m], p[m], draws);
      }
    }
  }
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
  FillKeepCdf(options.crossover_rate, std::min(dimension, 64), keep_cdf_[0]);
  FillKeepCdf(options.crossover_rate, dimension % 64 == 0 ? 64 : dimension % 64, keep_cdf_[1]);
}

void DifferentialEvolution::InitialiseGaussian(const Eigen::Ref<const Eigen::VectorXd>& mean,
                                               absl::Span<const Eigen::Matrix3d> covariances,
                                               std::mt19937_64& rng) {
  assert(mean.size() == dimension());
  assert(3 * static_cast<int>(covariances.size()) == dimension());
  const int blocks = static_cast<int>(covariances.size());
  Normals normals(rng);
  for (int j = 0; j < blocks; ++j) {
    const Eigen::Matrix3d factor = CovarianceFactor(covariances[j]);  // L_j, L_j L_jᵀ = P_j
    for (int n = 0; n < population_size(); ++n) {
      Eigen::Vector3d xi;
      for (int a = 0; a < 3; ++a) xi[a] = normals.Next();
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

const DifferentialEvolution::Summary& DifferentialEvolution::Run(Objective objective,
                                                                 std::mt19937_64& rng) {
  const int np = population_size();
  const bool bounded = options_.bounds_handling != BoundsHandling::kNone;
  const int window = options_.stall_generations;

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

  HalfDraws draws(rng);
  const IndexDraws indices(np, dimension());
  const TrialInputs inputs{population_,
                           lower_.data(),
                           upper_.data(),
                           options_.bounds_handling,
                           lower_.allFinite() && upper_.allFinite(),
                           options_.scale_factor,
                           keep_cdf_[0],
                           keep_cdf_[1],
                           indices};
  while (termination == TerminationReason::kMaxGenerations &&
         generation < options_.max_generations) {
    for (int i = 0; i < np; ++i) {
      auto trial = next_.col(i);
      if (bounded) {
        BuildTrial<true>(inputs, i, draws, trial.data());
      } else {
        BuildTrial<false>(inputs, i, draws, trial.data());
      }
      const double trial_cost = Sanitise(objective(trial));
      ++evaluations;
      if (trial_cost <= cost_[i]) {  // greedy selection, ties go to the trial
        next_cost_[i] = trial_cost;
      } else {
        trial = population_.col(i);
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
