// The per-frame calls of core/optimise allocate nothing once their objects
// exist: DifferentialEvolution::Run (with the allocation-free BoneObjective),
// BoneObjective's per-frame setters, BoneProjection::Project (with the
// constrained covariance) and BoneLengthEstimator::Add.
//
// This binary compiles the library sources itself with EIGEN_RUNTIME_NO_MALLOC
// and NDEBUG off (tests/core/optimise/CMakeLists.txt), so an Eigen heap
// allocation while set_is_malloc_allowed(false) aborts; the global operator
// new below also counts every other heap allocation (std containers) in the
// guarded regions. Two sanity tests show that both detectors fire.
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include "Eigen/Core"
#include "core/optimise/bone_length_estimator.h"
#include "core/optimise/bone_objective.h"
#include "core/optimise/bone_projection.h"
#include "core/optimise/differential_evolution.h"
#include "core/skeleton/builtin.h"
#include "gtest/gtest.h"
#include "tests/core/optimise/test_poses.h"

#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "this test needs EIGEN_RUNTIME_NO_MALLOC"
#endif
#ifdef NDEBUG
#error "this test needs NDEBUG off: Eigen's malloc check is an eigen_assert"
#endif

namespace {
bool counting = false;
long allocations = 0;

void* CountedAllocation(std::size_t size) {
  if (counting) ++allocations;
  void* memory = std::malloc(size == 0 ? 1 : size);
  if (memory == nullptr) throw std::bad_alloc();
  return memory;
}
}  // namespace

// Every form that pairs with the deletes below (the nothrow ones too:
// std::stable_sort's temporary buffer takes one and returns it through the
// sized delete; ASan reports the mismatch when only one side is replaced).
// The aligned forms (AlignedColumns) stay the library's, on both sides.
void* operator new(std::size_t size) { return CountedAllocation(size); }
void* operator new[](std::size_t size) { return CountedAllocation(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  if (counting) ++allocations;
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept {
  return operator new(size, tag);
}
void operator delete(void* memory) noexcept { std::free(memory); }
void operator delete[](void* memory) noexcept { std::free(memory); }
void operator delete(void* memory, std::size_t) noexcept { std::free(memory); }
void operator delete[](void* memory, std::size_t) noexcept { std::free(memory); }
void operator delete(void* memory, const std::nothrow_t&) noexcept { std::free(memory); }
void operator delete[](void* memory, const std::nothrow_t&) noexcept { std::free(memory); }

namespace mocap::optimise {
namespace {

// While alive: Eigen may not allocate (abort) and operator new is counted.
class NoAllocationScope {
 public:
  NoAllocationScope() {
    allocations = 0;
    counting = true;
    Eigen::internal::set_is_malloc_allowed(false);
  }
  ~NoAllocationScope() {
    Eigen::internal::set_is_malloc_allowed(true);
    counting = false;
  }
  NoAllocationScope(const NoAllocationScope&) = delete;
  NoAllocationScope& operator=(const NoAllocationScope&) = delete;
};

TEST(NoAllocationDeathTest, EigenAllocationInAGuardedRegionAborts) {
  EXPECT_DEATH(
      {
        NoAllocationScope guard;
        Eigen::VectorXd v = Eigen::VectorXd::Ones(100);
        std::exit(v.sum() > 0 ? 0 : 1);
      },
      "heap allocation is forbidden");
}

std::vector<int>* escaped = nullptr;  // keeps the compiler from eliding the allocation

TEST(NoAllocation, OperatorNewInAGuardedRegionIsCounted) {
  long seen = 0;
  {
    NoAllocationScope guard;
    escaped = new std::vector<int>(10, 1);
    seen = allocations;
  }
  delete escaped;
  EXPECT_EQ(seen, 2);  // the vector and its buffer
}

class OptimiseOnCmu21 : public ::testing::Test {
 protected:
  skeleton::Skeleton cmu21_ = *skeleton::BuiltIn("cmu21");
  motion::Positions truth_ = testing::StrideCmu21(cmu21_);
  Eigen::VectorXd reference_m_ = Eigen::VectorXd::Zero(cmu21_.bone_count());
  std::vector<Eigen::Matrix3d> covariances_;
  std::mt19937_64 rng_{99};

  void SetUp() override {
    for (int m = 0; m < cmu21_.bone_count(); ++m) {
      const skeleton::Bone& bone = cmu21_.bones()[m];
      reference_m_[m] = (truth_.col(bone.parent) - truth_.col(bone.child)).norm();
    }
    for (int j = 0; j < cmu21_.joint_count(); ++j) {
      covariances_.push_back(testing::RandomCovariance(0.03, rng_));
    }
  }
};

TEST_F(OptimiseOnCmu21, DifferentialEvolutionRunAndObjectiveAllocateNothing) {
  // D = 63, NP = 50, 200 generations, as the pipeline would run per frame.
  BoneObjective::Options objective_options;
  objective_options.data_weight_m = 0.001;
  BoneObjective objective = *BoneObjective::Create(cmu21_, objective_options);
  DifferentialEvolution::Options options;
  options.bounds_handling = BoundsHandling::kRedrawUniform;
  options.stall_generations = 0;  // all 200 generations
  DifferentialEvolution de = *DifferentialEvolution::Create(63, options);
  const motion::Positions estimate = testing::AddNoise(truth_, 0.03, rng_);
  const Eigen::VectorXd x = testing::Stack(estimate);
  const Eigen::VectorXd lower = x.array() - 0.1;
  const Eigen::VectorXd upper = x.array() + 0.1;
  int generations = 0;
  double best = 0.0;
  {
    NoAllocationScope guard;
    // Per frame: new reference and data term, bounds, population, run.
    const bool set = objective.SetReferenceLengths(reference_m_).ok() &&
                     objective.SetDataTerm(estimate, covariances_).ok() &&
                     de.SetBounds(lower, upper).ok();
    de.InitialiseGaussian(x, covariances_, rng_);
    const DifferentialEvolution::Summary& summary = de.Run(objective, rng_);
    generations = set ? summary.generations : -1;
    best = summary.best_objective;
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(generations, 200);
  EXPECT_LT(best, objective(x));
}

TEST_F(OptimiseOnCmu21, BoneProjectionAllocatesNothing) {
  BoneProjection::Options options;
  options.compute_constrained_covariance = true;
  BoneProjection projection = *BoneProjection::Create(cmu21_, options);
  const motion::Positions estimate = testing::AddNoise(truth_, 0.03, rng_);
  motion::Positions projected = motion::Positions::Zero(3, cmu21_.joint_count());
  BoneProjection::Summary summary;
  {
    NoAllocationScope guard;
    summary = projection.Project(estimate, covariances_, reference_m_, &projected);
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(summary.termination, BoneProjection::TerminationReason::kConverged);
  EXPECT_GT(summary.iterations, 0);
}

TEST_F(OptimiseOnCmu21, BoneLengthEstimatorAddAllocatesNothing) {
  BoneLengthEstimator::Options options;
  options.after_calibration = BoneLengthEstimator::AfterCalibration::kTrackMedian;
  BoneLengthEstimator estimator = *BoneLengthEstimator::Create(cmu21_, options);
  std::vector<motion::Frame> frames;
  for (int k = 0; k < 40; ++k) {
    motion::Frame frame;
    frame.positions_m = testing::AddNoise(truth_, 0.01, rng_);
    frame.confidence = Eigen::VectorXd::Ones(cmu21_.joint_count());
    frames.push_back(frame);
  }
  {
    NoAllocationScope guard;
    for (const motion::Frame& frame : frames) {
      estimator.Add(frame);
      estimator.Add(frame.positions_m);
    }
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(estimator.ready());
}

// The path `default` runs: gated running mean of debiased samples with the
// anthropometric prior and the left/right pooling (E3, E4) switched on.
TEST_F(OptimiseOnCmu21, BoneLengthEstimatorWithPriorAndCovariancesAllocatesNothing) {
  BoneLengthEstimator::Options options;
  options.window_frames = 10;
  options.after_calibration = BoneLengthEstimator::AfterCalibration::kRunningMean;
  options.prior_weight = 1000.0;
  options.symmetry_weight = 3000.0;
  BoneLengthEstimator estimator = *BoneLengthEstimator::Create(cmu21_, options);
  ASSERT_TRUE(estimator.uses_prior());
  std::vector<motion::Positions> poses;
  for (int k = 0; k < 40; ++k) poses.push_back(testing::AddNoise(truth_, 0.01, rng_));
  const std::vector<Eigen::Matrix3d> covariances(cmu21_.joint_count(),
                                                 Eigen::Matrix3d::Identity() * 1e-4);
  {
    NoAllocationScope guard;
    for (const motion::Positions& pose : poses) estimator.Add(pose, covariances, 0.7);
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(estimator.ready());
}

}  // namespace
}  // namespace mocap::optimise
