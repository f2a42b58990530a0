// Counts every heap allocation of the program that links alloc_counter.cpp (suhmo_bench and the
// float32 tests; never the library or the CLI), on every thread.
//
// alloc_counter.cpp replaces all the replaceable global allocation functions (operator new and
// new[], plain / nothrow / aligned / aligned+nothrow, and every matching delete) and, because
// Eigen allocates its temporaries with malloc rather than new, also interposes the C allocator
// (malloc, calloc, realloc, aligned_alloc, posix_memalign, memalign, valloc, pvalloc), forwarding
// to glibc's __libc_* entry points. A "block" is one successful call of any of them, so a
// `new` counts once (it is one block, obtained from malloc).
//
// For finding where a step allocates, a trace records the call stack of the next allocations
// (up to a fixed number, in static storage: tracing itself allocates nothing) and prints them
// grouped by stack, with file:line from addr2line.
//
// Under AddressSanitizer the sanitizer owns the allocator: nothing is replaced, and
// alloc_counting_available() is false.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>

namespace suhmo::alloc_counter {

struct AllocCounts {
  std::uint64_t blocks = 0;  ///< heap blocks handed out (malloc family, including those behind new)
  std::uint64_t news = 0;    ///< of which through a global operator new / new[]
  std::uint64_t bytes = 0;   ///< bytes requested
};

/// Totals since the program started (all threads).
AllocCounts alloc_counts();
inline AllocCounts operator-(const AllocCounts& a, const AllocCounts& b) {
  return {a.blocks - b.blocks, a.news - b.news, a.bytes - b.bytes};
}

/// False when the counting allocator is not installed (sanitizer builds).
bool alloc_counting_available();

/// Starts recording the call stacks of the next `max_traces` allocations (any thread).
void alloc_trace_begin(std::size_t max_traces = 16384);
/// Stops recording; returns how many allocations were traced.
std::size_t alloc_trace_end();
/// Prints the traced stacks grouped by identical stack, most frequent first, each frame of this
/// executable as function + file:line (addr2line, when present), others as library+offset, the
/// counter's own frames left out; then a summary by the innermost frame in the project's sources.
void alloc_trace_print(std::FILE* out, int max_frames = 10);

}  // namespace suhmo::alloc_counter
