// Per-frame cost of each core stage and method (docs/benchmarks.md), on a
// seeded noisy walk (AWGN σ = 7 cm) at 30 Hz.
//
//   build-load/bench/mocap_core_bench --benchmark_filter=Refiner
//
// Every benchmark reports `allocs_per_frame` (heap allocations per frame,
// counted by bench/counting_allocator.cc); BM_SessionBytes reports the heap a
// Refiner session holds after warming up plus sizeof(Refiner).
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "bench/bench_data.h"
#include "bench/counting_allocator.h"
#include "benchmark/benchmark.h"
#include "core/angles/joint_angles.h"
#include "core/filters/filter_bank.h"
#include "core/filters/fixed_lag_smoother.h"
#include "core/motion/motion.h"
#include "core/optimise/bone_objective.h"
#include "core/optimise/bone_projection.h"
#include "core/optimise/differential_evolution.h"
#include "core/pipeline/refiner.h"
#include "core/skeleton/builtin.h"

namespace mocap::bench {
namespace {

const char* const kSkeletons[] = {"lower6", "cmu21", "kinect_v2", "azure_kinect"};
const char* const kMethods[] = {"raw",     "kf",         "ekf",          "ukf",
                                "tkf",     "tkf+de_tkf", "tkf_u-de_tkf", "tkf_g-de_tkf",
                                "default", "one_euro",   "kf+projection"};
constexpr int kWarmupFrames = 90;  // 3 s at 30 Hz: bone lengths known, band filled

template <typename T>
T OrDie(absl::StatusOr<T> value) {
  if (!value.ok()) {
    std::fprintf(stderr, "bench: %s\n", value.status().ToString().c_str());
    std::abort();
  }
  return *std::move(value);
}

void OkOrDie(const absl::Status& status) {
  if (!status.ok()) {
    std::fprintf(stderr, "bench: %s\n", status.ToString().c_str());
    std::abort();
  }
}

// Frame k of the recording, played in a loop with capture times that keep
// increasing.
class Looper {
 public:
  explicit Looper(const motion::Recording& recording) : recording_(recording) {
    const auto& frames = recording.frames;
    period_us_ = frames.back().capture_time_us - frames.front().capture_time_us +
                 (frames[1].capture_time_us - frames[0].capture_time_us);
    frame_ = frames.front();
  }
  const motion::Frame& Next() {
    const int k = static_cast<int>(count_ % recording_.frame_count());
    const int64_t loop = count_ / recording_.frame_count();
    frame_.positions_m = recording_.frames[k].positions_m;
    frame_.confidence = recording_.frames[k].confidence;
    frame_.capture_time_us = recording_.frames[k].capture_time_us + loop * period_us_;
    ++count_;
    return frame_;
  }
  uint64_t count() const { return static_cast<uint64_t>(count_); }

 private:
  const motion::Recording& recording_;
  int64_t period_us_ = 0;
  int64_t count_ = 0;
  motion::Frame frame_;
};

void ReportAllocations(benchmark::State& state, const HeapCounts& before) {
  state.counters["allocs_per_frame"] =
      benchmark::Counter(static_cast<double>(CurrentHeap().allocations - before.allocations) /
                         static_cast<double>(std::max<int64_t>(1, state.iterations())));
}

// The filter bank alone (TKF, KF, TKF with the measurement noise learned
// from the data), by joint count.
void BM_FilterBank(benchmark::State& state) {
  const std::string skeleton = kSkeletons[state.range(0)];
  const motion::Recording noisy = NoisyWalk(skeleton, 30.0, 10.0);
  filters::FilterBank::Options options;
  options.method =
      state.range(1) == 1 ? filters::FilterMethod::kKalman : filters::FilterMethod::kTobit;
  options.adaptive_noise.measurement = state.range(1) == 2;
  const filters::FilterBank bank =
      OrDie(filters::FilterBank::Create(noisy.skeleton.joint_count(), options));
  filters::BankState bank_state = bank.InitialState();
  Looper looper(noisy);
  for (int k = 0; k < kWarmupFrames; ++k) OkOrDie(bank.Step(looper.Next(), bank_state));
  const HeapCounts before = CurrentHeap();
  for (auto _ : state) {
    OkOrDie(bank.Step(looper.Next(), bank_state));
    benchmark::DoNotOptimize(bank_state.joints.data());
  }
  ReportAllocations(state, before);
  const char* const kFilters[] = {" tkf", " kf", " tkf learned R"};
  state.SetLabel(skeleton + kFilters[state.range(1)] +
                 " J=" + std::to_string(noisy.skeleton.joint_count()));
}
BENCHMARK(BM_FilterBank)->ArgsProduct({{0, 1, 2, 3}, {0, 1, 2}});

// A whole Refiner::Push per method on cmu21, at the method's DefaultOptions:
// into a vector (BM_Refiner, a fresh RefinedFrame per frame), or refilling
// one caller-owned RefinedFrame as a server session streams
// (BM_RefinerReusedFrame: 0 allocations per frame for the methods without DE).
void RefinerPushes(benchmark::State& state, bool reuse_frame) {
  const std::string name = kMethods[state.range(0)];
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 10.0);
  const pipeline::MethodChoice choice = OrDie(pipeline::ParseMethodName(name));
  pipeline::Refiner refiner =
      OrDie(pipeline::Refiner::Create(noisy.skeleton, pipeline::DefaultOptions(choice)));
  Looper looper(noisy);
  std::vector<pipeline::RefinedFrame> out;
  out.reserve(4);
  pipeline::RefinedFrame result;
  const auto push = [&] {
    if (reuse_frame) {
      OkOrDie(refiner.Push(looper.count() + 1, looper.Next(), result).status());
      benchmark::DoNotOptimize(result.positions_m.data());
    } else {
      out.clear();
      OkOrDie(refiner.Push(looper.count() + 1, looper.Next(), out));
      benchmark::DoNotOptimize(out.data());
    }
  };
  for (int k = 0; k < kWarmupFrames; ++k) push();
  const HeapCounts before = CurrentHeap();
  for (auto _ : state) push();
  ReportAllocations(state, before);
  state.SetLabel(name);
}
void BM_Refiner(benchmark::State& state) { RefinerPushes(state, /*reuse_frame=*/false); }
void BM_RefinerReusedFrame(benchmark::State& state) { RefinerPushes(state, /*reuse_frame=*/true); }
BENCHMARK(BM_Refiner)->DenseRange(0, 10)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RefinerReusedFrame)->Arg(8)->Arg(10)->Unit(benchmark::kMicrosecond);

// TKF_G-DE at the paper-like budget: NP = 10·D (Storn's rule, D = 63 for
// cmu21), the full 200 generations (no stall test). With the true lengths
// given ("_ref"), so that DE runs from the first frames on.
void BM_RefinerPaperDe(benchmark::State& state) {
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 10.0);
  pipeline::Options options =
      pipeline::DefaultOptions(OrDie(pipeline::ParseMethodName("tkf_g-de_ref")));
  const Eigen::VectorXd lengths = WalkBoneLengths("cmu21", 30.0, 10.0);
  options.reference_bone_lengths_m.assign(lengths.data(), lengths.data() + lengths.size());
  options.evolution.population_size = static_cast<int>(state.range(0));
  options.evolution.max_generations = static_cast<int>(state.range(1));
  options.evolution.stall_generations = 0;
  pipeline::Refiner refiner = OrDie(pipeline::Refiner::Create(noisy.skeleton, options));
  Looper looper(noisy);
  std::vector<pipeline::RefinedFrame> out;
  for (int k = 0; k < 3; ++k) {
    out.clear();
    OkOrDie(refiner.Push(looper.count() + 1, looper.Next(), out));
  }
  int generations = 0;
  for (auto _ : state) {
    out.clear();
    OkOrDie(refiner.Push(looper.count() + 1, looper.Next(), out));
    generations = out.back().report.optimiser_generations;
  }
  state.counters["generations"] = generations;
  state.SetLabel("tkf_g-de_ref NP=" + std::to_string(state.range(0)) +
                 " G=" + std::to_string(state.range(1)));
}
BENCHMARK(BM_RefinerPaperDe)
    ->Args({50, 200})
    ->Args({630, 200})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(10);

// A streaming DE method (cmu21) at its DefaultOptions except NP and the
// generation cap: the per-frame cost of candidate defaults, with the mean
// generations DE ran per frame (the stall test stays on).
void BM_RefinerDeSettings(benchmark::State& state) {
  const char* const kDeMethods[] = {"tkf_g-de_tkf", "tkf+de_tkf", "tkf_u-de_tkf"};
  const std::string name = kDeMethods[state.range(0)];
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 10.0);
  pipeline::Options options = pipeline::DefaultOptions(OrDie(pipeline::ParseMethodName(name)));
  options.evolution.population_size = static_cast<int>(state.range(1));
  options.evolution.max_generations = static_cast<int>(state.range(2));
  pipeline::Refiner refiner = OrDie(pipeline::Refiner::Create(noisy.skeleton, options));
  Looper looper(noisy);
  std::vector<pipeline::RefinedFrame> out;
  out.reserve(4);
  for (int k = 0; k < kWarmupFrames; ++k) {
    out.clear();
    OkOrDie(refiner.Push(looper.count() + 1, looper.Next(), out));
  }
  int64_t generations = 0;
  int64_t frames = 0;
  for (auto _ : state) {
    out.clear();
    OkOrDie(refiner.Push(looper.count() + 1, looper.Next(), out));
    for (const pipeline::RefinedFrame& frame : out)
      generations += frame.report.optimiser_generations;
    frames += static_cast<int64_t>(out.size());
  }
  state.counters["generations_per_frame"] =
      static_cast<double>(generations) / static_cast<double>(std::max<int64_t>(1, frames));
  state.SetLabel(name + " NP=" + std::to_string(state.range(1)) +
                 " G<=" + std::to_string(state.range(2)));
}
BENCHMARK(BM_RefinerDeSettings)
    ->ArgsProduct({{0, 1, 2}, {50}, {200}})
    ->ArgsProduct({{0, 1, 2}, {12}, {40, 60}})
    ->Unit(benchmark::kMicrosecond);

// DE alone on the bone objective S (eq. 23) of one cmu21 frame, population
// uniform in a ±5 cm box around the noisy frame: NP and generations as given.
void BM_DifferentialEvolution(benchmark::State& state) {
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 1.0);
  const skeleton::Skeleton& skeleton = noisy.skeleton;
  optimise::BoneObjective objective = OrDie(optimise::BoneObjective::Create(skeleton, {}));
  const Eigen::VectorXd reference = WalkBoneLengths("cmu21", 30.0, 1.0);
  OkOrDie(objective.SetReferenceLengths(reference));
  optimise::DifferentialEvolution::Options options;
  options.population_size = static_cast<int>(state.range(0));
  options.max_generations = static_cast<int>(state.range(1));
  options.stall_generations = 0;
  optimise::DifferentialEvolution de =
      OrDie(optimise::DifferentialEvolution::Create(objective.dimension(), options));
  const Eigen::Map<const Eigen::VectorXd> center(noisy.frames[5].positions_m.data(),
                                                 objective.dimension());
  const Eigen::VectorXd lower = center.array() - 0.05;
  const Eigen::VectorXd upper = center.array() + 0.05;
  std::mt19937_64 rng(1);
  const HeapCounts before = CurrentHeap();
  for (auto _ : state) {
    de.InitialiseUniform(lower, upper, rng);
    // As the pipeline runs it: each generation's trials through Evaluate.
    const optimise::DifferentialEvolution::Summary& summary = de.RunBatch(
        [&objective](const Eigen::Ref<const Eigen::MatrixXd>& candidates,
                     Eigen::Ref<Eigen::VectorXd> values) {
          objective.Evaluate(candidates, values);
        },
        rng);
    benchmark::DoNotOptimize(summary.best_objective);
  }
  ReportAllocations(state, before);
  state.counters["evaluations"] = de.summary().evaluations;
}
BENCHMARK(BM_DifferentialEvolution)
    ->Args({50, 200})
    ->Args({630, 200})
    ->Unit(benchmark::kMillisecond);

// The covariance-weighted bone projection of a noisy cmu21 frame onto its
// true lengths: the exact SQP, and the `default` method's fast path.
void BM_BoneProjection(benchmark::State& state) {
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 10.0);
  const skeleton::Skeleton& skeleton = noisy.skeleton;
  optimise::BoneProjection::Options options;
  if (state.range(0) == 1) {
    options = pipeline::DefaultOptions(OrDie(pipeline::ParseMethodName("default"))).projection;
  }
  optimise::BoneProjection projection = OrDie(optimise::BoneProjection::Create(skeleton, options));
  // Filter-level error: the frames of a TKF run, covariances from it.
  const filters::FilterBank bank = OrDie(filters::FilterBank::Create(skeleton.joint_count(), {}));
  filters::BankState bank_state = bank.InitialState();
  Looper looper(noisy);
  for (int k = 0; k < kWarmupFrames; ++k) OkOrDie(bank.Step(looper.Next(), bank_state));
  motion::Positions estimate(3, skeleton.joint_count());
  std::vector<Eigen::Matrix3d> covariances(skeleton.joint_count());
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    estimate.col(j) = bank_state.joints[j].position_m();
    covariances[j] = bank_state.joints[j].position_covariance_m2();
  }
  const Eigen::VectorXd reference = WalkBoneLengths("cmu21", 30.0, 10.0);
  motion::Positions projected = estimate;
  const HeapCounts before = CurrentHeap();
  int iterations = 0;
  for (auto _ : state) {
    iterations = projection.Project(estimate, covariances, reference, &projected).iterations;
    benchmark::DoNotOptimize(projected.data());
  }
  ReportAllocations(state, before);
  state.counters["iterations"] = iterations;
  state.SetLabel(state.range(0) == 0 ? "exact SQP" : "default (fast path)");
}
BENCHMARK(BM_BoneProjection)->Arg(0)->Arg(1);

// Fixed-lag smoothing of a TKF bank: one Push per frame, and the window's
// smoothed positions.
void BM_FixedLagSmoother(benchmark::State& state) {
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 10.0);
  const int joints = noisy.skeleton.joint_count();
  const filters::FilterBank bank = OrDie(filters::FilterBank::Create(joints, {}));
  filters::FixedLagSmoother::Options options;
  options.lag_frames = static_cast<int>(state.range(0));
  const filters::FixedLagSmoother smoother =
      OrDie(filters::FixedLagSmoother::Create(joints, options));
  filters::BankState bank_state = bank.InitialState();
  filters::FixedLagState lag_state = smoother.InitialState();
  Looper looper(noisy);
  for (int k = 0; k < kWarmupFrames; ++k) {
    OkOrDie(bank.Step(looper.Next(), bank_state));
    OkOrDie(smoother.Push(bank_state, lag_state));
  }
  const HeapCounts before = CurrentHeap();
  for (auto _ : state) {
    state.PauseTiming();
    OkOrDie(bank.Step(looper.Next(), bank_state));
    state.ResumeTiming();
    OkOrDie(smoother.Push(bank_state, lag_state));
    benchmark::DoNotOptimize(smoother.SmoothWindow(lag_state));
  }
  ReportAllocations(state, before);
  state.SetLabel("lag " + std::to_string(state.range(0)) + " frames (SmoothWindow included)");
}
BENCHMARK(BM_FixedLagSmoother)->Arg(3)->Arg(10);

// Joint angles of one frame, per skeleton with angle definitions.
void BM_JointAngles(benchmark::State& state) {
  const std::string skeleton = state.range(0) == 0 ? "lower6" : "cmu21";
  const motion::Recording noisy = NoisyWalk(skeleton, 30.0, 1.0);
  const angles::JointAngles angles = OrDie(angles::JointAngles::Create(noisy.skeleton, {}));
  Eigen::VectorXd out(angles.angle_count());
  const HeapCounts before = CurrentHeap();
  int k = 0;
  for (auto _ : state) {
    angles.Compute(noisy.frames[k].positions_m, out);
    benchmark::DoNotOptimize(out.data());
    k = (k + 1) % noisy.frame_count();
  }
  ReportAllocations(state, before);
  state.SetLabel(skeleton + ", " + std::to_string(angles.angle_count()) + " angles");
}
BENCHMARK(BM_JointAngles)->Arg(0)->Arg(1);

// The heap one session's Refiner holds (cmu21) after 10 s at 30 Hz, plus
// sizeof(Refiner); the time is that of creating and warming the session.
void BM_SessionBytes(benchmark::State& state) {
  const std::string name = kMethods[state.range(0)];
  const int lag_ms = static_cast<int>(state.range(1));
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 10.0);
  pipeline::Options options = pipeline::DefaultOptions(OrDie(pipeline::ParseMethodName(name)));
  options.lag_ms = lag_ms;
  std::vector<pipeline::RefinedFrame> out;
  out.reserve(64);
  int64_t bytes = 0;
  for (auto _ : state) {
    const HeapCounts before = CurrentHeap();
    {
      pipeline::Refiner refiner = OrDie(pipeline::Refiner::Create(noisy.skeleton, options));
      for (int k = 0; k < noisy.frame_count(); ++k) {
        out.clear();
        OkOrDie(refiner.Push(static_cast<uint64_t>(k + 1), noisy.frames[k], out));
      }
      out.clear();
      bytes = CurrentHeap().live_bytes - before.live_bytes +
              static_cast<int64_t>(sizeof(pipeline::Refiner));
      benchmark::DoNotOptimize(refiner.frames_pushed());
    }
  }
  state.counters["bytes_per_session"] = static_cast<double>(bytes);
  state.SetLabel(name + (lag_ms > 0 ? " lag " + std::to_string(lag_ms) + " ms" : ""));
}
BENCHMARK(BM_SessionBytes)
    ->Args({8, 0})    // default
    ->Args({4, 0})    // tkf
    ->Args({7, 0})    // tkf_g-de_tkf
    ->Args({8, 333})  // default with 10 frames of lag
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

}  // namespace
}  // namespace mocap::bench

BENCHMARK_MAIN();
