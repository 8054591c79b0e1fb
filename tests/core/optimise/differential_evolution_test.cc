#include "core/optimise/differential_evolution.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <tuple>
#include <utility>
#include <vector>

#include "Eigen/Cholesky"
#include "Eigen/Geometry"
#include "core/optimise/bone_objective.h"
#include "core/skeleton/builtin.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/optimise/test_poses.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::optimise {
namespace {

using ::mocap::testing::MatricesNear;
using ::mocap::testing::StatusIs;
using ::testing::HasSubstr;
using Options = DifferentialEvolution::Options;
using TerminationReason = DifferentialEvolution::TerminationReason;

double Sphere(const Eigen::Ref<const Eigen::VectorXd>& x) { return x.squaredNorm(); }

// Σ 100 (x_{i+1} − x_i²)² + (1 − x_i)², minimum 0 at x = (1, ..., 1).
double Rosenbrock(const Eigen::Ref<const Eigen::VectorXd>& x) {
  double sum = 0.0;
  for (int i = 0; i + 1 < x.size(); ++i) {
    sum += 100.0 * std::pow(x[i + 1] - x[i] * x[i], 2) + std::pow(1.0 - x[i], 2);
  }
  return sum;
}

DifferentialEvolution MakeDe(int dimension, const Options& options) {
  absl::StatusOr<DifferentialEvolution> de = DifferentialEvolution::Create(dimension, options);
  EXPECT_TRUE(de.ok()) << de.status();
  return *std::move(de);
}

TEST(DifferentialEvolution, FindsTheSphereMinimumInTwoToTenDimensions) {
  // Closed form: min ‖x‖² = 0 at x = 0. Stop at f ≤ 1e-12, i.e. ‖x‖ ≤ 1e-6.
  for (int d = 2; d <= 10; ++d) {
    Options options;
    options.population_size = 10 * d;  // Storn's rule NP = 10 D
    options.max_generations = 3000;
    options.stall_generations = 0;
    options.objective_target = 1e-12;
    DifferentialEvolution de = MakeDe(d, options);
    std::mt19937_64 rng(100 + d);
    de.InitialiseUniform(Eigen::VectorXd::Constant(d, -5.0), Eigen::VectorXd::Constant(d, 5.0),
                         rng);
    const DifferentialEvolution::Summary& summary = de.Run(Sphere, rng);
    EXPECT_EQ(summary.termination, TerminationReason::kTargetReached) << "D = " << d;
    EXPECT_LE(summary.best_objective, 1e-12) << "D = " << d;
    EXPECT_LE(summary.best.norm(), 1e-6) << "D = " << d;
    EXPECT_DOUBLE_EQ(Sphere(summary.best), summary.best_objective);
  }
}

TEST(DifferentialEvolution, FindsTheRosenbrockMinimumInTwoToTenDimensions) {
  // Closed form: the minimum is 0 at (1, ..., 1). Near it f ≈ δᵀHδ/2 with the
  // Hessian's smallest eigenvalue ~0.4 (D = 10), so f ≤ 1e-10 puts every
  // |δ_i| within ~3e-5; the test allows 1e-4. F = 0.7: with F = 0.5 and
  // NP = 50 the population collapses before the optimum in most seeds at
  // D = 5 (an independent Python DE/rand/1/bin does the same); Storn's rule
  // is F in [0.5, 1].
  for (int d = 2; d <= 10; ++d) {
    Options options;
    options.population_size = std::max(30, 10 * d);
    options.scale_factor = 0.7;
    options.max_generations = 20000;
    options.stall_generations = 0;
    options.objective_target = 1e-10;
    DifferentialEvolution de = MakeDe(d, options);
    std::mt19937_64 rng(7 + d);
    de.InitialiseUniform(Eigen::VectorXd::Constant(d, -2.0), Eigen::VectorXd::Constant(d, 2.0),
                         rng);
    const DifferentialEvolution::Summary& summary = de.Run(Rosenbrock, rng);
    EXPECT_EQ(summary.termination, TerminationReason::kTargetReached) << "D = " << d;
    EXPECT_TRUE(MatricesNear(summary.best, Eigen::VectorXd::Ones(d), 1e-4)) << "D = " << d;
  }
}

TEST(DifferentialEvolution, IsDeterministicForASeed) {
  // Ten generations: long enough to exercise every draw, short enough that
  // two seeds have not yet converged to the same optimum.
  Options options;
  options.max_generations = 10;
  auto run = [&options](uint64_t seed) {
    DifferentialEvolution de = MakeDe(4, options);
    std::mt19937_64 rng(seed);
    de.InitialiseUniform(Eigen::VectorXd::Constant(4, -2.0), Eigen::VectorXd::Constant(4, 2.0),
                         rng);
    de.Run(Rosenbrock, rng);
    return de;
  };
  const DifferentialEvolution first = run(42);
  const DifferentialEvolution again = run(42);
  const DifferentialEvolution other = run(43);
  EXPECT_TRUE(MatricesNear(again.population(), first.population(), 0.0));
  EXPECT_EQ(again.summary().best_objective, first.summary().best_objective);
  EXPECT_EQ(again.summary().generations, first.summary().generations);
  EXPECT_FALSE(MatricesNear(other.population(), first.population(), 1e-3));
}

// Every trial of `generations` generations of a population that never
// changes (each trial costs 1 > 0, the members' cost), with its target: the
// objective is called for targets 0..NP−1 in order within a generation.
struct Trials {
  Eigen::MatrixXd population;
  std::vector<Eigen::VectorXd> trials;
  std::vector<int> targets;
};
Trials RecordTrials(int dimension, const Options& options, int generations, uint64_t seed) {
  Options fixed = options;
  fixed.max_generations = generations;
  fixed.stall_generations = 0;
  DifferentialEvolution de = MakeDe(dimension, fixed);
  std::mt19937_64 rng(seed);
  de.InitialiseUniform(Eigen::VectorXd::Constant(dimension, -1.0),
                       Eigen::VectorXd::Constant(dimension, 1.0), rng);
  Trials out;
  out.population = de.population();
  const int np = de.population_size();
  int calls = 0;
  de.Run(
      [&](const Eigen::Ref<const Eigen::VectorXd>& x) {
        if (calls++ < np) return 0.0;  // the initial evaluation
        out.trials.push_back(x);
        out.targets.push_back((calls - np - 1) % np);
        return 1.0;
      },
      rng);
  return out;
}

TEST(DifferentialEvolution, CrossoverTakesEachComponentIndependentlyWithProbabilityCr) {
  // Binomial crossover: u_j = v_j when U_j < CR or j = j_rand, so a component
  // is the parent's with probability (1 − CR)(1 − 1/D), two components both
  // with (1 − CR)²(1 − 2/D), and the number of parent components has mean
  // (1 − CR)(D − 1) and variance (1 − CR)·CR·(D − 1) (Binomial(D − 1, 1 − CR)
  // given j_rand). Checked within 5 standard errors of the sample estimates,
  // for D = 10 and, across two 64-component blocks, D = 70, with CR = 0.9 and
  // CR = 0.3 (the draw takes the smaller side of each block).
  for (const auto& [dimension, cr] : {std::pair<int, double>{10, 0.9}, {70, 0.9}, {70, 0.3}}) {
    Options options;
    options.population_size = 8;
    options.crossover_rate = cr;
    const int generations = 2000;
    const Trials t = RecordTrials(dimension, options, generations, 99);
    const double n = static_cast<double>(t.trials.size());
    ASSERT_EQ(t.trials.size(), static_cast<size_t>(8 * generations));
    Eigen::VectorXd parent_share = Eigen::VectorXd::Zero(dimension);
    double both_01 = 0.0, count_sum = 0.0, count_sq = 0.0;
    for (size_t s = 0; s < t.trials.size(); ++s) {
      const auto from_parent =
          (t.trials[s].array() == t.population.col(t.targets[s]).array()).cast<double>();
      parent_share += from_parent.matrix();
      both_01 += from_parent[0] * from_parent[dimension - 1];
      const double count = from_parent.sum();
      count_sum += count;
      count_sq += count * count;
    }
    const double q = 1.0 - cr;
    const double d = dimension;
    const double p1 = q * (1.0 - 1.0 / d);
    const double p2 = q * q * (1.0 - 2.0 / d);
    for (int j = 0; j < dimension; ++j) {
      EXPECT_NEAR(parent_share[j] / n, p1, 5 * std::sqrt(p1 * (1 - p1) / n)) << "j = " << j;
    }
    EXPECT_NEAR(both_01 / n, p2, 5 * std::sqrt(p2 * (1 - p2) / n)) << "D = " << dimension;
    const double mean = count_sum / n;
    const double variance = count_sq / n - mean * mean;
    const double expected_variance = q * cr * (d - 1);
    EXPECT_NEAR(mean, q * (d - 1), 5 * std::sqrt(expected_variance / n)) << "D = " << dimension;
    // The sample variance's standard error, for a binomial, is below
    // √(2/n)·σ² + √(μ4/n); 10 % of σ² is far beyond 5 of them at n = 16000.
    EXPECT_NEAR(variance, expected_variance, 0.1 * expected_variance) << "D = " << dimension;
  }
}

TEST(DifferentialEvolution, MutationIndicesAreUniformOverDistinctTriplesOtherThanTheTarget) {
  // D = 1: the one component is j_rand, always the mutant v = x_r1 + F (x_r2 −
  // x_r3). Members at distinct powers of 4 make v identify (r1, r2, r3): each
  // target's (NP − 1)(NP − 2)(NP − 3) = 60 ordered triples of distinct
  // indices ≠ i must appear equally often (a χ² test with 59 degrees of
  // freedom per target; 100 is beyond its 99.9 % point, 98.3).
  constexpr int kMembers = 6;
  Options options;
  options.population_size = kMembers;
  options.scale_factor = 0.5;
  options.max_generations = 6000;
  options.stall_generations = 0;
  DifferentialEvolution de = MakeDe(1, options);
  for (int n = 0; n < kMembers; ++n) de.mutable_population()(0, n) = std::pow(4.0, n);
  std::map<std::tuple<int, int, int, int>, int> counts;
  int calls = 0;
  std::mt19937_64 rng(5);
  bool decoded_all = true;
  de.Run(
      [&](const Eigen::Ref<const Eigen::VectorXd>& x) {
        if (calls++ < kMembers) return 0.0;
        const int target = (calls - kMembers - 1) % kMembers;
        bool found = false;
        for (int r1 = 0; r1 < kMembers && !found; ++r1) {
          for (int r2 = 0; r2 < kMembers && !found; ++r2) {
            for (int r3 = 0; r3 < kMembers && !found; ++r3) {
              if (std::pow(4.0, r1) + 0.5 * (std::pow(4.0, r2) - std::pow(4.0, r3)) == x[0]) {
                ++counts[{target, r1, r2, r3}];
                found = r2 != r3;
              }
            }
          }
        }
        decoded_all = decoded_all && found;
        return 1.0;
      },
      rng);
  ASSERT_TRUE(decoded_all);
  ASSERT_EQ(counts.size(), static_cast<size_t>(kMembers * 60));
  std::vector<double> chi2(kMembers, 0.0);
  const double expected = 6000.0 / 60.0;
  for (const auto& [key, count] : counts) {
    const auto [target, r1, r2, r3] = key;
    EXPECT_TRUE(r1 != target && r2 != target && r3 != target && r1 != r2 && r1 != r3 && r2 != r3);
    chi2[target] += (count - expected) * (count - expected) / expected;
  }
  for (int target = 0; target < kMembers; ++target) EXPECT_LT(chi2[target], 100.0) << target;
}

TEST(DifferentialEvolution, StopsWhenTheBestStallsForTheWindow) {
  // A constant objective never improves: best[g − G] − best[g] = 0 ≤ η first
  // holds at g = G, after NP + NP·G evaluations.
  Options options;
  options.population_size = 8;
  options.stall_generations = 5;
  DifferentialEvolution de = MakeDe(3, options);
  std::mt19937_64 rng(1);
  de.InitialiseUniform(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), rng);
  const auto& summary = de.Run([](const auto&) { return 1.0; }, rng);
  EXPECT_EQ(summary.termination, TerminationReason::kStalled);
  EXPECT_EQ(summary.generations, 5);
  EXPECT_EQ(summary.evaluations, 8 * 6);
}

TEST(DifferentialEvolution, StallToleranceComparesTheImprovementOverTheWindow) {
  // f = 2^−g after generation g (counted through the calls): over a window of
  // 3 generations the best improves by 2^−(g−3) − 2^−g = 7·2^−g, which is
  // ≤ η = 7·2^−10 first at g = 10.
  Options options;
  options.population_size = 4;
  options.stall_generations = 3;
  options.stall_tolerance = 7.0 * std::pow(2.0, -10);
  options.max_generations = 100;
  DifferentialEvolution de = MakeDe(2, options);
  std::mt19937_64 rng(3);
  de.InitialiseUniform(Eigen::Vector2d::Zero(), Eigen::Vector2d::Ones(), rng);
  int calls = 0;
  const auto& summary =
      de.Run([&calls](const auto&) { return std::pow(2.0, -(calls++ / 4)); }, rng);
  EXPECT_EQ(summary.termination, TerminationReason::kStalled);
  EXPECT_EQ(summary.generations, 10);
}

TEST(DifferentialEvolution, StopsAtTheGenerationCapOrTheTarget) {
  Options options;
  options.population_size = 6;
  options.max_generations = 7;
  options.stall_generations = 0;
  DifferentialEvolution de = MakeDe(2, options);
  std::mt19937_64 rng(5);
  de.InitialiseUniform(Eigen::Vector2d::Constant(-1), Eigen::Vector2d::Constant(1), rng);
  const auto& capped = de.Run(Sphere, rng);
  EXPECT_EQ(capped.termination, TerminationReason::kMaxGenerations);
  EXPECT_EQ(capped.generations, 7);
  EXPECT_EQ(capped.evaluations, 6 * 8);

  options.objective_target = std::numeric_limits<double>::infinity();  // met by any member
  DifferentialEvolution at_once = MakeDe(2, options);
  at_once.InitialiseUniform(Eigen::Vector2d::Constant(-1), Eigen::Vector2d::Constant(1), rng);
  const auto& reached = at_once.Run(Sphere, rng);
  EXPECT_EQ(reached.termination, TerminationReason::kTargetReached);
  EXPECT_EQ(reached.generations, 0);
  EXPECT_EQ(reached.evaluations, 6);
}

TEST(DifferentialEvolution, CarriedPopulationNeverGetsWorse) {
  // Greedy selection keeps each member unless a trial is at least as good, so
  // the best of a population carried through one-generation runs cannot rise.
  Options options;
  options.population_size = 12;
  options.max_generations = 1;
  options.stall_generations = 0;
  DifferentialEvolution de = MakeDe(5, options);
  std::mt19937_64 rng(11);
  de.InitialiseUniform(Eigen::VectorXd::Constant(5, -2), Eigen::VectorXd::Constant(5, 2), rng);
  double previous = std::numeric_limits<double>::infinity();
  for (int frame = 0; frame < 50; ++frame) {
    const auto& summary = de.Run(Rosenbrock, rng);
    EXPECT_LE(summary.best_objective, previous);
    EXPECT_EQ(summary.initial_best_objective,
              frame == 0 ? summary.initial_best_objective : previous);
    previous = summary.best_objective;
  }
  // And a population written through mutable_population() is what Run starts
  // from: the optimum planted in column 3 is found at once.
  de.mutable_population().col(3).setOnes();
  const auto& summary = de.Run(Rosenbrock, rng);
  EXPECT_EQ(summary.initial_best_objective, 0.0);
  EXPECT_EQ(summary.best_objective, 0.0);
}

TEST(DifferentialEvolution, BoundsHandlingKeepsEveryTrialInTheBox) {
  // Sphere centred at 3 in the box [−1, 1]^4: the constrained optimum is the
  // corner (1, 1, 1, 1). Without bounds handling DE leaves the box.
  const Eigen::VectorXd lower = Eigen::VectorXd::Constant(4, -1.0);
  const Eigen::VectorXd upper = Eigen::VectorXd::Constant(4, 1.0);
  for (BoundsHandling handling :
       {BoundsHandling::kNone, BoundsHandling::kRedrawUniform, BoundsHandling::kMidpointToParent}) {
    Options options;
    options.population_size = 20;
    options.max_generations = 300;
    options.bounds_handling = handling;
    DifferentialEvolution de = MakeDe(4, options);
    ASSERT_TRUE(de.SetBounds(lower, upper).ok());
    std::mt19937_64 rng(17);
    de.InitialiseUniform(lower, upper, rng);
    int outside = 0;
    const auto& summary = de.Run(
        [&](const Eigen::Ref<const Eigen::VectorXd>& x) {
          if ((x.array() < lower.array()).any() || (x.array() > upper.array()).any()) ++outside;
          return (x.array() - 3.0).matrix().squaredNorm();
        },
        rng);
    if (handling == BoundsHandling::kNone) {
      EXPECT_GT(outside, 0);
      EXPECT_GT(summary.best.minCoeff(), 1.5);  // heads for the free optimum at 3
    } else {
      EXPECT_EQ(outside, 0) << static_cast<int>(handling);
      EXPECT_TRUE(MatricesNear(summary.best, upper, 1e-6)) << static_cast<int>(handling);
    }
  }
}

TEST(DifferentialEvolution, RedrawAgainstAHalfInfiniteBoxKeepsTrialsInsideAndFinite) {
  // Components 0, 1 in [−1, 1] (redrawn), 2, 3 in [−1, ∞) (the midpoint rule
  // on the finite side). The sphere centred at (3, 3, −3, −3) has its
  // constrained optimum at (1, 1, −1, −1): the redraws must reach the upper
  // bound of the first two, the midpoints the lower bound of the others,
  // and no trial may leave the box or be ∞ (lower + U·(∞ − lower)) or NaN.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const Eigen::Vector4d lower(-1.0, -1.0, -1.0, -1.0);
  const Eigen::Vector4d upper(1.0, 1.0, kInf, kInf);
  const Eigen::Vector4d centre(3.0, 3.0, -3.0, -3.0);
  Options options;
  options.population_size = 20;
  options.max_generations = 300;
  options.bounds_handling = BoundsHandling::kRedrawUniform;
  DifferentialEvolution de = MakeDe(4, options);
  ASSERT_TRUE(de.SetBounds(lower, upper).ok());
  std::mt19937_64 rng(23);
  de.InitialiseUniform(lower, Eigen::Vector4d::Constant(1.0), rng);
  int bad = 0;
  const auto& summary = de.Run(
      [&](const Eigen::Ref<const Eigen::VectorXd>& x) {
        if (!x.allFinite() || (x.array() < lower.array()).any() ||
            (x.array() > upper.array()).any()) {
          ++bad;
        }
        return (x - centre).squaredNorm();
      },
      rng);
  EXPECT_EQ(bad, 0);
  EXPECT_TRUE(MatricesNear(summary.best, Eigen::Vector4d(1.0, 1.0, -1.0, -1.0), 1e-6));
}

TEST(DifferentialEvolution, NaNObjectiveValuesAreNeverSelected) {
  // NaN on the half-space x0 > 0: DE must still converge to the boundary
  // optimum of the sphere restricted to x0 ≤ 0, which is 0 itself.
  Options options;
  options.population_size = 20;
  options.max_generations = 400;
  DifferentialEvolution de = MakeDe(2, options);
  std::mt19937_64 rng(23);
  de.InitialiseUniform(Eigen::Vector2d(-3, -3), Eigen::Vector2d(3, 3), rng);
  const auto& summary = de.Run(
      [](const Eigen::Ref<const Eigen::VectorXd>& x) {
        return x[0] > 0.0 ? std::numeric_limits<double>::quiet_NaN() : x.squaredNorm();
      },
      rng);
  EXPECT_FALSE(std::isnan(summary.best_objective));
  EXPECT_LE(summary.best[0], 0.0);
  EXPECT_LT(summary.best_objective, 1e-8);
}

TEST(DifferentialEvolution, GaussianInitialisationHasTheBlockMeansAndCovariances) {
  // (27) per 3-block; the sample moments of NP draws agree with χ_j, P_j to
  // within a few standard errors: σ/√NP for the mean, ~σ²·√(2/NP) for the
  // covariance entries.
  constexpr int kMembers = 40000;
  Options options;
  options.population_size = kMembers;
  DifferentialEvolution de = MakeDe(6, options);
  Eigen::VectorXd mean(6);
  mean << 0.1, 1.0, -0.3, 0.5, 0.4, 0.2;
  std::mt19937_64 rng(31);
  const std::vector<Eigen::Matrix3d> covariances = {testing::RandomCovariance(0.05, rng),
                                                    testing::RandomCovariance(0.02, rng)};
  de.InitialiseGaussian(mean, covariances, rng);
  for (int j = 0; j < 2; ++j) {
    const Eigen::MatrixXd block = de.population().middleRows(3 * j, 3);
    const Eigen::Vector3d sample_mean = block.rowwise().mean();
    const Eigen::MatrixXd centred = block.colwise() - sample_mean;
    const Eigen::Matrix3d sample_covariance = centred * centred.transpose() / (kMembers - 1);
    const double sigma = std::sqrt(covariances[j].diagonal().maxCoeff());
    EXPECT_TRUE(MatricesNear(sample_mean, mean.segment<3>(3 * j), 5 * sigma / std::sqrt(kMembers)));
    EXPECT_TRUE(MatricesNear(sample_covariance, covariances[j],
                             5 * sigma * sigma * std::sqrt(2.0 / kMembers)));
  }
}

TEST(DifferentialEvolution, GaussianInitialisationAcceptsASemiDefiniteCovariance) {
  // Rank one, P = s sᵀ: every draw lies on the line χ + t·s.
  Options options;
  options.population_size = 200;
  DifferentialEvolution de = MakeDe(3, options);
  const Eigen::Vector3d s(0.01, 0.02, -0.02);
  const std::vector<Eigen::Matrix3d> covariance = {s * s.transpose()};
  std::mt19937_64 rng(37);
  de.InitialiseGaussian(Eigen::Vector3d(1, 2, 3), covariance, rng);
  const Eigen::MatrixXd offsets = de.population().colwise() - Eigen::Vector3d(1, 2, 3);
  double spread = 0.0;
  for (int n = 0; n < offsets.cols(); ++n) {
    const Eigen::Vector3d offset = offsets.col(n);
    EXPECT_LT(offset.cross(s).norm(), 1e-10);
    spread = std::max(spread, offset.norm());
  }
  EXPECT_GT(spread, 0.01);  // the draws do spread along the line
}

TEST(DifferentialEvolution, UniformInitialisationFillsTheBox) {
  Options options;
  options.population_size = 20000;
  DifferentialEvolution de = MakeDe(3, options);
  const Eigen::Vector3d lower(-1.0, 0.0, 10.0);
  const Eigen::Vector3d upper(1.0, 0.5, 10.0);  // a zero-width side stays at 10
  std::mt19937_64 rng(41);
  de.InitialiseUniform(lower, upper, rng);
  const Eigen::MatrixXd& population = de.population();
  for (int j = 0; j < 3; ++j) {
    EXPECT_GE(population.row(j).minCoeff(), lower[j]);
    EXPECT_LE(population.row(j).maxCoeff(), upper[j]);
    // Mean of U[l, u] is (l + u)/2, standard error (u − l)/√(12·NP).
    EXPECT_NEAR(population.row(j).mean(), 0.5 * (lower[j] + upper[j]),
                5 * (upper[j] - lower[j]) / std::sqrt(12.0 * 20000) + 1e-12);
  }
}

TEST(DifferentialEvolution, ReachesTheReferenceBoneLengthsOnASkeleton) {
  // The paper's use: S of eq. 23 over the bones, the population drawn around
  // a noisy pose (eq. 27 with P = σ²I). The true lengths are those of the
  // hand-built pose, so S = 0 is reachable; DE must get S below 1 mm.
  for (const char* name : {"lower6", "cmu21"}) {
    const skeleton::Skeleton skeleton = *skeleton::BuiltIn(name);
    const motion::Positions truth = skeleton.joint_count() == 6 ? testing::StepLower6(skeleton)
                                                                : testing::StrideCmu21(skeleton);
    BoneObjective objective = *BoneObjective::Create(skeleton, {});
    ASSERT_TRUE(objective.SetReferenceLengths(motion::BoneLengths(skeleton, truth)).ok());
    std::mt19937_64 rng(2021);
    const motion::Positions noisy = testing::AddNoise(truth, 0.02, rng);
    const std::vector<Eigen::Matrix3d> covariances(skeleton.joint_count(),
                                                   0.02 * 0.02 * Eigen::Matrix3d::Identity());
    Options options;
    options.population_size = 50;
    options.max_generations = 3000;
    options.stall_generations = 0;
    options.objective_target = 1e-3;
    DifferentialEvolution de = MakeDe(3 * skeleton.joint_count(), options);
    de.InitialiseGaussian(testing::Stack(noisy), covariances, rng);
    const auto& summary = de.Run(objective, rng);
    EXPECT_GT(summary.initial_best_objective, 0.05) << name;  // the start is far off
    EXPECT_EQ(summary.termination, TerminationReason::kTargetReached) << name;
    EXPECT_LT(objective.BoneDeviation(summary.best), 1e-3) << name;
  }
}

TEST(DifferentialEvolution, RunBatchWithTheBoneObjectiveIsRunExactly) {
  // The batch path (BoneObjective::Evaluate, 8 candidates at a time where
  // the CPU allows) must change nothing: the same draws, the same costs to
  // the bit, hence the same population, with a box (the redraw rule) and a
  // data term (S'). NP = 21 leaves a partial group of 5.
  const skeleton::Skeleton skeleton = *skeleton::BuiltIn("cmu21");
  const motion::Positions truth = testing::StrideCmu21(skeleton);
  BoneObjective::Options objective_options;
  objective_options.data_weight_m = 0.01;
  BoneObjective objective = *BoneObjective::Create(skeleton, objective_options);
  ASSERT_TRUE(objective.SetReferenceLengths(motion::BoneLengths(skeleton, truth)).ok());
  std::mt19937_64 noise(5);
  const motion::Positions noisy = testing::AddNoise(truth, 0.03, noise);
  const std::vector<Eigen::Matrix3d> covariances(skeleton.joint_count(),
                                                 0.03 * 0.03 * Eigen::Matrix3d::Identity());
  ASSERT_TRUE(objective.SetDataTerm(noisy, covariances).ok());
  Options options;
  options.population_size = 21;
  options.max_generations = 40;
  options.bounds_handling = BoundsHandling::kRedrawUniform;
  const Eigen::VectorXd center = testing::Stack(noisy);
  auto run = [&](bool batch) {
    DifferentialEvolution de = MakeDe(3 * skeleton.joint_count(), options);
    EXPECT_TRUE(de.SetBounds(center.array() - 0.05, center.array() + 0.05).ok());
    std::mt19937_64 rng(77);
    de.InitialiseUniform(center.array() - 0.05, center.array() + 0.05, rng);
    if (batch) {
      de.RunBatch(
          [&](const Eigen::Ref<const Eigen::MatrixXd>& candidates,
              Eigen::Ref<Eigen::VectorXd> values) { objective.Evaluate(candidates, values); },
          rng);
    } else {
      de.Run(objective, rng);
    }
    return de;
  };
  const DifferentialEvolution one = run(false);
  const DifferentialEvolution batched = run(true);
  EXPECT_TRUE(MatricesNear(batched.population(), one.population(), 0.0));
  EXPECT_EQ(batched.summary().best_objective, one.summary().best_objective);
  EXPECT_EQ(batched.summary().evaluations, one.summary().evaluations);
  EXPECT_LT(one.summary().best_objective, one.summary().initial_best_objective);  // it ran
}

TEST(DifferentialEvolution, CreateAndSetBoundsRejectBadInput) {
  auto invalid = [](Options options, const char* field) {
    EXPECT_THAT(DifferentialEvolution::Create(3, options),
                StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr(field)));
  };
  Options options;
  options.population_size = 3;
  invalid(options, "population_size");
  options = {};
  options.scale_factor = 0.0;
  invalid(options, "scale_factor");
  options.scale_factor = 2.5;
  invalid(options, "scale_factor");
  options = {};
  options.crossover_rate = 1.5;
  invalid(options, "crossover_rate");
  options = {};
  options.max_generations = -1;
  invalid(options, "max_generations");
  options = {};
  options.stall_tolerance = -1e-3;
  invalid(options, "stall_tolerance");
  options = {};
  options.stall_generations = -2;
  invalid(options, "stall_generations");
  options = {};
  options.objective_target = std::numeric_limits<double>::quiet_NaN();
  invalid(options, "objective_target");
  EXPECT_THAT(DifferentialEvolution::Create(0, {}),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("dimension")));

  DifferentialEvolution de = MakeDe(2, {});
  EXPECT_THAT(de.SetBounds(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("length")));
  EXPECT_THAT(de.SetBounds(Eigen::Vector2d(0, 2), Eigen::Vector2d(1, 1)),
              StatusIs(absl::StatusCode::kInvalidArgument, HasSubstr("component 1")));
}

}  // namespace
}  // namespace mocap::optimise
