// Per-frame cost of the proto conversions the service makes (cmu21): a
// station's Frame built and serialised, the server's parse and validation,
// and the RefinedFrame built and serialised.
//
//   build-load/bench/mocap_wire_bench
#include <cstdio>
#include <string>
#include <vector>

#include "bench/bench_data.h"
#include "bench/counting_allocator.h"
#include "benchmark/benchmark.h"
#include "core/pipeline/refined_frame.h"
#include "core/pipeline/refiner.h"
#include "proto/wire/frame_conversion.h"

namespace mocap::bench {
namespace {

namespace v1 = ::mocap::refine::v1;

void ReportAllocations(benchmark::State& state, const HeapCounts& before) {
  state.counters["allocs_per_frame"] =
      benchmark::Counter(static_cast<double>(CurrentHeap().allocations - before.allocations) /
                         static_cast<double>(std::max<int64_t>(1, state.iterations())));
}

void BM_FrameToProtoAndSerialize(benchmark::State& state) {
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 1.0);
  std::string bytes;
  const HeapCounts before = CurrentHeap();
  uint64_t k = 0;
  for (auto _ : state) {
    const v1::Frame frame = wire::FrameToProto(k + 1, noisy.frames[k % noisy.frame_count()]);
    frame.SerializeToString(&bytes);
    benchmark::DoNotOptimize(bytes.data());
    ++k;
  }
  ReportAllocations(state, before);
  state.counters["bytes"] = static_cast<double>(bytes.size());
}
BENCHMARK(BM_FrameToProtoAndSerialize);

void BM_ParseAndFrameFromProto(benchmark::State& state) {
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 1.0);
  const std::string bytes = wire::FrameToProto(1, noisy.frames[3]).SerializeAsString();
  v1::Frame frame;
  const HeapCounts before = CurrentHeap();
  for (auto _ : state) {
    frame.ParseFromString(bytes);
    absl::StatusOr<wire::DecodedFrame> decoded =
        wire::FrameFromProto(frame, noisy.skeleton.joint_count(), {});
    benchmark::DoNotOptimize(decoded->frame.positions_m.data());
  }
  ReportAllocations(state, before);
}
BENCHMARK(BM_ParseAndFrameFromProto);

void BM_RefinedFrameToProtoAndSerialize(benchmark::State& state) {
  const motion::Recording noisy = NoisyWalk("cmu21", 30.0, 1.0);
  absl::StatusOr<pipeline::Refiner> refiner =
      pipeline::Refiner::Create(noisy.skeleton, pipeline::DefaultOptions({}));
  std::vector<pipeline::RefinedFrame> out;
  for (int k = 0; k < noisy.frame_count(); ++k) {
    if (!refiner->Push(static_cast<uint64_t>(k + 1), noisy.frames[k], out).ok()) std::abort();
  }
  const pipeline::RefinedFrame& refined = out.back();
  v1::RefinedFrame proto;
  std::string bytes;
  const HeapCounts before = CurrentHeap();
  for (auto _ : state) {
    proto.Clear();  // RefinedFrameToProto appends to the repeated fields
    wire::RefinedFrameToProto(refined, &proto);
    proto.SerializeToString(&bytes);
    benchmark::DoNotOptimize(bytes.data());
  }
  ReportAllocations(state, before);
  state.counters["bytes"] = static_cast<double>(bytes.size());
}
BENCHMARK(BM_RefinedFrameToProtoAndSerialize);

}  // namespace
}  // namespace mocap::bench

BENCHMARK_MAIN();
