// A counting allocator for the benchmark programs: replaces the C allocator
// (counting_allocator.cc) so a benchmark can report how many heap
// allocations a step makes and how many bytes a session holds.
//
//   HeapCounts before = CurrentHeap();
//   auto refiner = pipeline::Refiner::Create(skeleton, options);
//   int64_t bytes = CurrentHeap().live_bytes - before.live_bytes;
//
// The C allocator is replaced (malloc, free, ...), so Eigen and operator new
// are both counted. Bytes are malloc_usable_size of each block (what the
// allocator really reserved, not what was asked for); glibc's per-block
// header (8 bytes) is not included.
#ifndef MOCAP_BENCH_COUNTING_ALLOCATOR_H_
#define MOCAP_BENCH_COUNTING_ALLOCATOR_H_

#include <cstdint>

namespace mocap::bench {

struct HeapCounts {
  int64_t allocations = 0;  // operator new calls since the start of the program
  int64_t live_bytes = 0;   // usable bytes of the blocks not yet deleted
};

HeapCounts CurrentHeap();

}  // namespace mocap::bench

#endif  // MOCAP_BENCH_COUNTING_ALLOCATOR_H_
