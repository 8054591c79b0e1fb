// FilterBank::Step and FixedLagSmoother::Push allocate nothing per frame.
//
// This target compiles core/filters' sources itself with EIGEN_RUNTIME_NO_MALLOC
// and without NDEBUG (so Eigen's malloc check is live inside the library code
// too), and replaces the global operator new to count every other heap
// allocation (std containers, strings) between Arm() and Disarm().
#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "Eigen/Core"
#include "core/filters/filter_bank.h"
#include "core/filters/fixed_lag_smoother.h"
#include "gtest/gtest.h"
#include "tests/core/filters/filter_test_util.h"

#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "this test must be compiled with EIGEN_RUNTIME_NO_MALLOC"
#endif
#ifdef NDEBUG
#error "this test must be compiled without NDEBUG, or Eigen's malloc check is a no-op"
#endif

namespace {

std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};

}  // namespace

void* operator new(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace mocap::filters {
namespace {

using ::mocap::filters::testing::MakeSineTake;
using ::mocap::filters::testing::SineTakeOptions;
using ::mocap::filters::testing::SyntheticTake;

// Forbids Eigen heap allocation and counts operator new until Disarm().
void Arm() {
  g_allocations = 0;
  g_counting = true;
  Eigen::internal::set_is_malloc_allowed(false);
}
long Disarm() {
  Eigen::internal::set_is_malloc_allowed(true);
  g_counting = false;
  return g_allocations;
}

TEST(AllocationGuard, CatchesStdAndEigenHeapAllocations) {
  // The guards themselves must be able to fail.
  Arm();
  std::vector<int>* v = new std::vector<int>(8);
  const long counted = Disarm();
  delete v;
  EXPECT_GE(counted, 2);
  EXPECT_DEATH(
      {
        Eigen::internal::set_is_malloc_allowed(false);
        Eigen::VectorXd dynamic(64);
        dynamic.setZero();
      },
      "heap allocation is forbidden");
}

TEST(FilterBank, StepAndFixedLagPushAllocateNothingPerFrame) {
  SineTakeOptions take_options;
  take_options.seed = 71;
  take_options.frame_count = 150;
  take_options.spike_probability = 0.05;
  take_options.drop_probability = 0.1;
  SyntheticTake take = MakeSineTake(take_options);
  for (int k = 0; k < take.recording.frame_count(); k += 7)
    take.recording.frames[k].confidence[3] = 0.0;
  for (const FilterMethod method : {FilterMethod::kKalman, FilterMethod::kExtended,
                                    FilterMethod::kUnscented, FilterMethod::kTobit}) {
    FilterBank::Options options;
    options.method = method;
    options.velocity_window_frames = 20;  // the band is active for most frames
    options.reinitialise_after_coasting_frames = 2;
    const FilterBank bank = *FilterBank::Create(6, options);
    FixedLagSmoother::Options lag_options;
    lag_options.lag_frames = 8;
    const FixedLagSmoother smoother = *FixedLagSmoother::Create(6, lag_options);
    BankState state = bank.InitialState();
    FixedLagState lag = smoother.InitialState();
    const size_t joints_capacity = state.joints.capacity();
    const size_t window_capacity = state.velocity_window_mps.capacity();
    const size_t lag_capacity = lag.filtered.capacity();
    motion::Positions corrected(3, 6);  // allocated outside the guarded region
    for (const motion::Frame& frame : take.recording.frames) {
      Arm();
      const absl::Status step = bank.Step(frame, state);
      const absl::Status push = smoother.Push(state, lag);
      const long allocations = Disarm();
      ASSERT_TRUE(step.ok()) << step;
      ASSERT_TRUE(push.ok()) << push;
      ASSERT_EQ(allocations, 0) << "method " << static_cast<int>(method);
      for (int j = 0; j < 6; ++j) corrected.col(j) = state.joints[j].position_m();
      Arm();
      const absl::Status set = bank.SetPositions(corrected, state);
      ASSERT_EQ(Disarm(), 0);
      ASSERT_TRUE(set.ok());
    }
    // Nothing grew: the vectors are exactly as InitialState() made them.
    EXPECT_EQ(state.joints.capacity(), joints_capacity);
    EXPECT_EQ(state.velocity_window_mps.capacity(), window_capacity);
    EXPECT_EQ(lag.filtered.capacity(), lag_capacity);
    EXPECT_TRUE(lag.has_output);
  }
}

}  // namespace
}  // namespace mocap::filters
