#include "core/optimise/differential_evolution.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>  // std::swap

#include "Eigen/Cholesky"
#include "Eigen/Eigenvalues"
#include "absl/strings/str_cat.h"
#include "core/optimise/simd_kernels.h"

namespace mocap::optimise {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// Trials built, evaluated and judged together: a multiple of 8 (the batch
// objective's SIMD width) whose D = 63 block (16 KB) stays in the L1 cache.
constexpr int kTrialBlock = 32;

// The draw scheme. Draws are written out here rather than taken from
// <random>'s distributions, whose sequences differ between standard
// libraries: with these, a seed gives the same run everywhere.
// Initialisation draws from the caller's std::mt19937_64; Run seeds its own
// xoshiro256++ from four of its outputs (RunEngine) and takes every draw of
// the generations from that. Even so an engine output costs more than most of
// what is done with it, so each draw spends as few outputs as its
// distribution allows:
//   - r1, r2, r3 (uniform over the ordered triples of distinct members ≠ i,
//     no rejection) and j_rand from one output by a batched multiply-shift;
//   - the crossover of each block of 64 components as K ~ Binomial(64, 1 − CR)
//     parent components (CDF against one output) at uniformly drawn distinct
//     positions, i.e. exactly independent Bernoulli(CR) components (to double
//     precision) from about two outputs;
//   - a bounds redraw from a 32-bit half.
// The trial is built without a branch per component (simd_kernels.h: AVX-512
// where the CPU has it, the same bits as the portable code), and only mutant
// components outside the box are repaired.

__extension__ using Uint128 = unsigned __int128;  // GCC and Clang; __extension__ for -Wpedantic

// xoshiro256++ (Blackman and Vigna, "Scrambled linear pseudorandom number
// generators", 2021): 256 bits of state, period 2^256 − 1, a few integer
// operations per 64-bit output where std::mt19937_64 regenerates a 312-word
// table (that regeneration was a seventh of a DE run). Seeded from the
// caller's engine, so the caller's seed still fixes the run.
class RunEngine {
 public:
  explicit RunEngine(std::mt19937_64& seed) {
    for (uint64_t& word : state_) word = seed();
    if ((state_[0] | state_[1] | state_[2] | state_[3]) == 0) state_[0] = 1;  // the one bad state
  }

  uint64_t operator()() {
    const uint64_t result = Rotate(state_[0] + state_[3], 23) + state_[0];
    const uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = Rotate(state_[3], 45);
    return result;
  }

 private:
  static uint64_t Rotate(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  uint64_t state_[4];
};

// Uniform in [0, 1): the top 53 bits of one engine output.
double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);  // 2^-53
}

// 32-bit draws, both halves of every 64-bit engine output (low half first).
class HalfDraws {
 public:
  explicit HalfDraws(RunEngine& rng) : rng_(rng) {}

  RunEngine& engine() { return rng_; }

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
  RunEngine& rng_;
  uint32_t high_ = 0;
  bool has_high_ = false;
};

// The 32-bit draws of the bounds redraws (one per repaired component), taken
// from the engine in bulk so the trial kernel reads the next ones as an array.
class RedrawStream {
 public:
  explicit RedrawStream(RunEngine& rng) : rng_(rng) {}

  // At least 72 values from here on: one block of a trial uses at most 64,
  // and the vector kernel reads up to 8 past them (simd_kernels.h).
  const uint32_t* Reserve() {
    if (filled_ - next_ < 72) Refill();
    return buffer_ + next_;
  }
  void Consume(int count) { next_ += count; }

 private:
  static constexpr int kCapacity = 256;

  void Refill() {  // keeps the unread values first, then both halves of new outputs
    int size = filled_ - next_;
    std::copy(buffer_ + next_, buffer_ + filled_, buffer_);
    for (; size + 2 <= kCapacity; size += 2) {
      const uint64_t draw = rng_();
      buffer_[size] = static_cast<uint32_t>(draw);
      buffer_[size + 1] = static_cast<uint32_t>(draw >> 32);
    }
    next_ = 0;
    filled_ = size;
  }

  RunEngine& rng_;
  uint32_t buffer_[kCapacity] = {};
  int next_ = 0;    // the next unread value
  int filled_ = 0;  // values in buffer_
};

// The members a trial mixes (eq. 22) and its j_rand.
struct MutationIndices {
  int r1 = 0;
  int r2 = 0;
  int r3 = 0;
  int j_rand = 0;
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

  void Draw(HalfDraws& draws, int i, MutationIndices& out) const {
    int& r1 = out.r1;
    int& r2 = out.r2;
    int& r3 = out.r3;
    int& j_rand = out.j_rand;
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

// guide[t] = the least k with cdf[k] > t·2^56, t = 0..255: a draw x with top
// byte t has K ≥ guide[t], so the search for K starts there and takes one or
// two steps (Chen and Asau's guide table) instead of about (1 − CR)·width.
void FillKeepGuide(const uint64_t* cdf, int width, uint8_t* guide) {
  int k = 0;
  for (int t = 0; t < 256; ++t) {
    const uint64_t start = static_cast<uint64_t>(t) << 56;
    while (k < width && cdf[k] <= start) ++k;
    guide[t] = static_cast<uint8_t>(k);
  }
}

// The binomial crossover of one block of `width` ≤ 64 components as a bit
// mask (bit k = 1: component k comes from the mutant), each bit independently
// 1 with probability CR. Drawn as the number K of parent components, K ~
// Binomial(width, 1 − CR) by its CDF (FillKeepCdf, searched from the guide
// table) against one 64-bit output, then which K (or, when fewer, which
// width − K mutant components) as a uniform subset: positions of
// ⌈log2 width⌉ bits each from the engine's outputs, a position past the
// block or already taken rejected (each accepted one is then uniform over the
// positions left, so the subset is uniform). Every mask with K parent
// components has probability P(K)/C(width, K) = (1 − CR)^K CR^(width − K),
// the product of independent Bernoulli(CR) draws, from about two engine
// outputs per block (one 32-bit draw per component would take width/2).
uint64_t CrossoverMask(const uint64_t* cdf, const uint8_t* guide, int width, RunEngine& rng) {
  const uint64_t all = width == 64 ? ~uint64_t{0} : (uint64_t{1} << width) - 1;
  // K = the least k with x < cdf[k] (small when CR is high).
  const uint64_t x = rng();
  int keep = guide[x >> 56];
  while (keep < width && x >= cdf[keep]) ++keep;
  // The smaller side as the subset, so at most 32 positions are drawn.
  const bool choose_kept = 2 * keep <= width;
  const int count = choose_kept ? keep : width - keep;
  const int bits = width <= 1 ? 1 : 64 - __builtin_clzll(static_cast<uint64_t>(width - 1));
  const uint64_t position_mask = (uint64_t{1} << bits) - 1;
  uint64_t subset = 0;
  uint64_t word = 0;
  int bits_left = 0;
  for (int chosen = 0; chosen < count;) {
    if (bits_left < bits) {
      word = rng();
      bits_left = 64;
    }
    const auto position = static_cast<int>(word & position_mask);
    word >>= bits;
    bits_left -= bits;
    const uint64_t bit = uint64_t{1} << position;  // position < 64
    if (position < width && (subset & bit) == 0) {
      subset |= bit;
      ++chosen;
    }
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

// A mutant component v that left [lower, upper] (or is NaN) of a redraw
// against a box with an infinite side, the one case the kernel leaves to the
// caller: redrawn (32 bits, a grid of 2^-32 of the box) where both of its
// sides are finite, else the midpoint rule.
double RedrawOrMidpoint(double lower, double upper, double v, double parent, HalfDraws& draws) {
  if (std::isfinite(lower) && std::isfinite(upper)) {
    return lower + draws.Uniform01() * (upper - lower);
  }
  return internal::MidpointRepair(lower, upper, v, parent);
}

// The columns and box one trial is built from.
struct TrialInputs {
  const AlignedColumns& population;  // D × NP, the previous generation
  const double* lower;               // D, the box; null when unbounded
  const double* upper;
  double scale_factor;        // F
  const uint64_t* full_cdf;   // FillKeepCdf of the blocks of 64 components
  const uint64_t* last_cdf;   // and of the last block when it is shorter
  const uint8_t* full_guide;  // FillKeepGuide of each
  const uint8_t* last_guide;
  const IndexDraws& indices;
  internal::RepairRule rule;                   // the repairs the kernel makes itself
  internal::MutateBlockFunction mutate_block;  // simd_kernels.h, this CPU's fastest
};

// One trial u of target i (eq. 22, binomial crossover) into `trial`, with the
// mutant components that left the box repaired. The mutation and crossover
// of each block of 64 components is one kernel call (branch-free, see
// simd_kernels.h); only the mutant components outside the box (a few per
// trial) are visited here, in increasing order.
void BuildTrial(const TrialInputs& in, int i, const MutationIndices& r, HalfDraws& draws,
                RedrawStream& redraws, double* trial) {
  const int d = in.population.rows();
  const int j_rand = r.j_rand;
  const double* x1 = in.population.column(r.r1);
  const double* x2 = in.population.column(r.r2);
  const double* x3 = in.population.column(r.r3);
  const double* parent = in.population.column(i);
  const bool bounded = in.lower != nullptr;
  for (int base = 0; base < d; base += 64) {
    const int width = d - base < 64 ? d - base : 64;
    uint64_t take = width == 64 ? CrossoverMask(in.full_cdf, in.full_guide, width, draws.engine())
                                : CrossoverMask(in.last_cdf, in.last_guide, width, draws.engine());
    if (j_rand >= base && j_rand < base + width) take |= uint64_t{1} << (j_rand - base);
    const internal::MutateBlockArgs block{
        x1 + base,
        x2 + base,
        x3 + base,
        parent + base,
        bounded ? in.lower + base : nullptr,
        bounded ? in.upper + base : nullptr,
        in.scale_factor,
        take,
        width,
        in.rule,
        in.rule == internal::RepairRule::kRedraw ? redraws.Reserve() : nullptr,
        trial + base};
    const uint64_t outside = in.mutate_block(block);
    if (in.rule == internal::RepairRule::kRedraw) {
      redraws.Consume(__builtin_popcountll(outside));
      continue;
    }
    if (in.rule != internal::RepairRule::kReport) continue;
    for (uint64_t left = outside; left != 0; left &= left - 1) {
      const int m = base + __builtin_ctzll(left);
      trial[m] = RedrawOrMidpoint(in.lower[m], in.upper[m], trial[m], parent[m], draws);
    }
  }
}

// Asks the cache for the columns the next trial reads while this one is
// built: three random columns of a population that outgrows the L1 cache
// (NP·D·8 bytes, 476 KB for NP = 945, D = 63) otherwise stall every trial.
void PrefetchColumns(const AlignedColumns& population, const MutationIndices& r) {
  const auto bytes = static_cast<size_t>(population.stride()) * sizeof(double);
  for (const int column : {r.r1, r.r2, r.r3}) {
    const char* start = reinterpret_cast<const char*>(population.column(column));
    for (size_t offset = 0; offset < bytes; offset += 64) __builtin_prefetch(start + offset);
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
      population_(dimension, options.population_size),
      trials_(dimension, options.population_size),
      cost_(Eigen::VectorXd::Constant(options.population_size, kInfinity)),
      trial_cost_(Eigen::VectorXd::Constant(options.population_size, kInfinity)),
      trial_target_(options.population_size, 0),
      lower_(Eigen::VectorXd::Constant(dimension, -kInfinity)),
      upper_(Eigen::VectorXd::Constant(dimension, kInfinity)),
      best_history_(Eigen::VectorXd::Constant(options.stall_generations + 1, kInfinity)) {
  summary_.best = Eigen::VectorXd::Zero(dimension);
  const int widths[2] = {std::min(dimension, 64), dimension % 64 == 0 ? 64 : dimension % 64};
  for (int t = 0; t < 2; ++t) {
    FillKeepCdf(options.crossover_rate, widths[t], keep_cdf_[t]);
    FillKeepGuide(keep_cdf_[t], widths[t], keep_guide_[t]);
  }
}

void DifferentialEvolution::InitialiseGaussian(const Eigen::Ref<const Eigen::VectorXd>& mean,
                                               absl::Span<const Eigen::Matrix3d> covariances,
                                               std::mt19937_64& rng) {
  assert(mean.size() == dimension());
  assert(3 * static_cast<int>(covariances.size()) == dimension());
  const int blocks = static_cast<int>(covariances.size());
  AlignedColumns::View population = population_.matrix();
  Normals normals(rng);
  for (int j = 0; j < blocks; ++j) {
    const Eigen::Matrix3d factor = CovarianceFactor(covariances[j]);  // L_j, L_j L_jᵀ = P_j
    for (int n = 0; n < population_size(); ++n) {
      Eigen::Vector3d xi;
      for (int a = 0; a < 3; ++a) xi[a] = normals.Next();
      population.col(n).segment<3>(3 * j) = mean.segment<3>(3 * j) + factor * xi;  // (27)
    }
  }
}

void DifferentialEvolution::InitialiseUniform(const Eigen::Ref<const Eigen::VectorXd>& lower,
                                              const Eigen::Ref<const Eigen::VectorXd>& upper,
                                              std::mt19937_64& rng) {
  assert(lower.size() == dimension() && upper.size() == dimension());
  AlignedColumns::View population = population_.matrix();
  for (int n = 0; n < population_size(); ++n) {
    for (int j = 0; j < dimension(); ++j) {
      population(j, n) = lower[j] + Uniform01(rng) * (upper[j] - lower[j]);  // (28)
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
  return RunBatch(
      [&objective](const Eigen::Ref<const Eigen::MatrixXd>& candidates,
                   Eigen::Ref<Eigen::VectorXd> values) {
        for (Eigen::Index c = 0; c < candidates.cols(); ++c)
          values[c] = objective(candidates.col(c));
      },
      rng);
}

const DifferentialEvolution::Summary& DifferentialEvolution::RunBatch(BatchObjective objective,
                                                                      std::mt19937_64& rng) {
  const int np = population_size();
  const bool bounded = options_.bounds_handling != BoundsHandling::kNone;
  const int window = options_.stall_generations;

  int evaluations = np;
  objective(population_.matrix(), cost_);
  for (int i = 0; i < np; ++i) cost_[i] = Sanitise(cost_[i]);
  Eigen::Index best_index = 0;
  double best = cost_.minCoeff(&best_index);
  summary_.initial_best_objective = best;
  best_history_[0] = best;

  TerminationReason termination = TerminationReason::kMaxGenerations;
  int generation = 0;
  if (best <= options_.objective_target) termination = TerminationReason::kTargetReached;

  RunEngine engine(rng);
  HalfDraws draws(engine);
  RedrawStream redraws(engine);
  const IndexDraws indices(np, dimension());
  const bool box_finite = lower_.allFinite() && upper_.allFinite();
  // The kernel repairs by the redraw (finite box) or the midpoint rule; a
  // redraw against a half-infinite box is left to RepairOutside.
  internal::RepairRule rule = internal::RepairRule::kReport;
  if (options_.bounds_handling == BoundsHandling::kMidpointToParent) {
    rule = internal::RepairRule::kMidpoint;
  } else if (options_.bounds_handling == BoundsHandling::kRedrawUniform && box_finite) {
    rule = internal::RepairRule::kRedraw;
  }
  const TrialInputs inputs{population_,
                           bounded ? lower_.data() : nullptr,
                           bounded ? upper_.data() : nullptr,
                           options_.scale_factor,
                           keep_cdf_[0],
                           keep_cdf_[1],
                           keep_guide_[0],
                           keep_guide_[1],
                           indices,
                           rule,
                           internal::BestMutateBlock()};
  while (termination == TerminationReason::kMaxGenerations &&
         generation < options_.max_generations) {
    // A deferred generation, block by block: a block's trials (trial i + 1's
    // members drawn while trial i is built, so their columns are on their
    // way to the cache when read), their evaluation, then their selection
    // against the previous generation's costs. The trials that win are kept
    // packed at the front of trials_ and copied into the population only
    // once the whole generation is judged: its memory is the population
    // plus the winners (late in a run, few), not a second population, so
    // NP = 945, D = 63 still fits the L2 cache.
    int accepted = 0;
    MutationIndices upcoming;
    indices.Draw(draws, 0, upcoming);
    for (int start = 0; start < np; start += kTrialBlock) {
      const int count = std::min(kTrialBlock, np - start);
      const int first = accepted;  // this block's trials go to the free columns from here
      for (int k = 0; k < count; ++k) {
        const int i = start + k;
        const MutationIndices current = upcoming;
        if (i + 1 < np) {
          indices.Draw(draws, i + 1, upcoming);
          PrefetchColumns(population_, upcoming);
        }
        BuildTrial(inputs, i, current, draws, redraws, trials_.column(first + k));
      }
      objective(trials_.matrix().middleCols(first, count), trial_cost_.segment(first, count));
      evaluations += count;
      // Greedy selection, ties to the trial; a winner moves down over the
      // losers before it.
      for (int k = 0; k < count; ++k) {
        const double value = Sanitise(trial_cost_[first + k]);
        if (!(value <= cost_[start + k])) continue;
        if (accepted != first + k) {
          std::copy_n(trials_.column(first + k), trials_.stride(), trials_.column(accepted));
        }
        trial_cost_[accepted] = value;
        trial_target_[accepted] = start + k;
        ++accepted;
      }
    }
    for (int a = 0; a < accepted; ++a) {
      std::copy_n(trials_.column(a), trials_.stride(), population_.column(trial_target_[a]));
      cost_[trial_target_[a]] = trial_cost_[a];
    }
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

  summary_.best = population_.matrix().col(best_index);
  summary_.best_objective = best;
  summary_.best_index = static_cast<int>(best_index);
  summary_.generations = generation;
  summary_.evaluations = evaluations;
  summary_.termination = termination;
  return summary_;
}

}  // namespace mocap::optimise
