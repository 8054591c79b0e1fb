// Refiner::Push into a caller-owned RefinedFrame allocates nothing once the
// session is warm: the steady state of a streaming session (server/session.cc).
//
// The C allocator itself is replaced in this binary (glibc forwards to its
// __libc_* entry points, as bench/counting_allocator.cc does), so operator
// new, Eigen's dynamic matrices (std::malloc) and the C library are all
// counted inside the guarded regions. Under ASan or TSan, which own malloc,
// the replacement is left out and the tests skip. A sanity test shows that
// the counter fires.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "core/noise/noise_model.h"
#include "core/pipeline/refiner.h"
#include "core/synth/walk.h"
#include "gtest/gtest.h"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define MOCAP_COUNTS_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define MOCAP_COUNTS_MALLOC 0
#endif
#endif
#ifndef MOCAP_COUNTS_MALLOC
#define MOCAP_COUNTS_MALLOC 1
#endif

namespace {
bool counting = false;
int64_t allocations = 0;
}  // namespace

#if MOCAP_COUNTS_MALLOC
extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t count, size_t size);
void* __libc_realloc(void* block, size_t size);
void* __libc_memalign(size_t alignment, size_t size);
void __libc_free(void* block);

void* malloc(size_t size) {
  if (counting) ++allocations;
  return __libc_malloc(size);
}
void* calloc(size_t count, size_t size) {
  if (counting) ++allocations;
  return __libc_calloc(count, size);
}
void* realloc(void* block, size_t size) {
  if (counting) ++allocations;
  return __libc_realloc(block, size);
}
void* memalign(size_t alignment, size_t size) {
  if (counting) ++allocations;
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(size_t alignment, size_t size) {
  if (counting) ++allocations;
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, size_t alignment, size_t size) {
  if (counting) ++allocations;
  void* block = __libc_memalign(alignment, size);
  if (block == nullptr) return 12;  // ENOMEM
  *out = block;
  return 0;
}
void free(void* block) { __libc_free(block); }
}
#endif

namespace mocap::pipeline {
namespace {

// Counts the allocations made while alive.
class CountAllocations {
 public:
  CountAllocations() {
    allocations = 0;
    counting = true;
  }
  ~CountAllocations() { counting = false; }
  CountAllocations(const CountAllocations&) = delete;
  CountAllocations& operator=(const CountAllocations&) = delete;
};

#define SKIP_WITHOUT_COUNTING()                                      \
  if (!MOCAP_COUNTS_MALLOC) {                                        \
    GTEST_SKIP() << "malloc belongs to the sanitizer in this build"; \
  }

std::vector<double>* escaped = nullptr;  // keeps the compiler from eliding the allocation

TEST(RefinerNoMalloc, TheCounterSeesAnAllocation) {
  SKIP_WITHOUT_COUNTING();
  int64_t counted = 0;
  {
    CountAllocations scope;
    escaped = new std::vector<double>(100, 1.0);
    Eigen::VectorXd v = Eigen::VectorXd::Ones(100);
    counted = allocations;
    EXPECT_GT(v.sum(), 0.0);
  }
  delete escaped;
  // The std::vector object and its buffer (operator new), Eigen's buffer (malloc).
  EXPECT_EQ(counted, 3);
}

// A 10 s synthetic cmu21 walk at 30 Hz with AWGN (σ = 7 cm), some joints of
// some frames missing (NaN), as a capture station sends them.
motion::Recording NoisyWalk() {
  synth::WalkOptions walk;
  walk.skeleton = "cmu21";
  walk.duration_s = 10.0;
  walk.rate_hz = 30.0;
  walk.seed = 5;
  noise::NoiseOptions noise;
  noise.model = noise::NoiseModel::kAwgn;
  motion::Recording noisy = *noise::Corrupt(*synth::Walk(walk), noise, 5);
  for (size_t k = 100; k < noisy.frames.size(); k += 17) {
    noisy.frames[k].positions_m.col(static_cast<Eigen::Index>(k % 21)).setConstant(std::nan(""));
  }
  return noisy;
}

class SteadyState : public ::testing::TestWithParam<std::string> {};

TEST_P(SteadyState, PushIntoOneRefinedFrameAllocatesNothing) {
  SKIP_WITHOUT_COUNTING();
  static const motion::Recording noisy = NoisyWalk();
  Options options = DefaultOptions(*ParseMethodName(GetParam()));
  absl::StatusOr<Refiner> refiner = Refiner::Create(noisy.skeleton, options);
  ASSERT_TRUE(refiner.ok()) << refiner.status();
  RefinedFrame result;
  constexpr int kWarmupFrames = 90;  // 3 s: bone lengths known, every buffer sized
  for (int k = 0; k < kWarmupFrames; ++k) {
    ASSERT_TRUE(refiner->Push(k + 1, noisy.frames[k], result).ok());
  }
  int64_t counted = 0;
  int refined = 0;
  {
    CountAllocations scope;
    for (int k = kWarmupFrames; k < noisy.frame_count(); ++k) {
      const absl::StatusOr<bool> ready = refiner->Push(k + 1, noisy.frames[k], result);
      if (ready.ok() && *ready) ++refined;
    }
    counted = allocations;
  }
  EXPECT_EQ(refined, noisy.frame_count() - kWarmupFrames);
  EXPECT_EQ(counted, 0) << GetParam() << ": allocations over "
                        << noisy.frame_count() - kWarmupFrames << " frames";
  EXPECT_EQ(result.positions_m.cols(), 21);
}

INSTANTIATE_TEST_SUITE_P(NonDeMethods, SteadyState,
                         ::testing::Values("raw", "kf", "ekf", "ukf", "tkf", "default", "one_euro",
                                           "kf+projection"),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           std::string name = info.param;
                           for (char& c : name) {
                             if (c == '+') c = '_';
                           }
                           return name;
                         });

}  // namespace
}  // namespace mocap::pipeline
