#include "bench/counting_allocator.h"

#include <malloc.h>

#include <atomic>
#include <cstddef>

// glibc's own entry points: the replacements below count and forward to them.
extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t count, size_t size);
void* __libc_realloc(void* block, size_t size);
void* __libc_memalign(size_t alignment, size_t size);
void __libc_free(void* block);
}

namespace mocap::bench {
namespace {

std::atomic<int64_t> allocations{0};
std::atomic<int64_t> live_bytes{0};

void* Counted(void* block) {
  if (block != nullptr) {
    allocations.fetch_add(1, std::memory_order_relaxed);
    live_bytes.fetch_add(static_cast<int64_t>(malloc_usable_size(block)),
                         std::memory_order_relaxed);
  }
  return block;
}

void Uncount(void* block) {
  if (block != nullptr) {
    live_bytes.fetch_sub(static_cast<int64_t>(malloc_usable_size(block)),
                         std::memory_order_relaxed);
  }
}

}  // namespace

HeapCounts CurrentHeap() {
  return {allocations.load(std::memory_order_relaxed), live_bytes.load(std::memory_order_relaxed)};
}

}  // namespace mocap::bench

// The C allocator itself is replaced (glibc allows it), so operator new,
// Eigen's dynamic matrices (std::malloc) and the C library are all counted.
extern "C" {
void* malloc(size_t size) { return mocap::bench::Counted(__libc_malloc(size)); }
void* calloc(size_t count, size_t size) {
  return mocap::bench::Counted(__libc_calloc(count, size));
}
void* realloc(void* block, size_t size) {
  mocap::bench::Uncount(block);
  return mocap::bench::Counted(__libc_realloc(block, size));
}
void* memalign(size_t alignment, size_t size) {
  return mocap::bench::Counted(__libc_memalign(alignment, size));
}
void* aligned_alloc(size_t alignment, size_t size) {
  return mocap::bench::Counted(__libc_memalign(alignment, size));
}
int posix_memalign(void** out, size_t alignment, size_t size) {
  void* block = mocap::bench::Counted(__libc_memalign(alignment, size));
  if (block == nullptr) return 12;  // ENOMEM
  *out = block;
  return 0;
}
void free(void* block) {
  mocap::bench::Uncount(block);
  __libc_free(block);
}
}
