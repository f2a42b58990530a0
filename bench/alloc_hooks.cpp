// bench/hooks.hpp's allocation hooks for suhmo_bench, on the counting allocator of
// alloc_counter.hpp.
#include <cstdio>
#include <cstdlib>

#include "bench/alloc_counter.hpp"
#include "bench/hooks.hpp"

namespace suhmo::bench_hooks {

std::int64_t heap_allocations() {
  if (!alloc_counter::alloc_counting_available()) return -1;
  return static_cast<std::int64_t>(alloc_counter::alloc_counts().blocks);
}

void trace_allocations(int count) {
  if (count <= 0) return;
  alloc_counter::alloc_trace_begin(static_cast<std::size_t>(count));
  std::atexit([] {
    alloc_counter::alloc_trace_end();
    alloc_counter::alloc_trace_print(stderr);
  });
}

}  // namespace suhmo::bench_hooks
