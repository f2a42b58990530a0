// A counting allocator for the benchmark executable only (never linked into the library or the
// CLI): interposes the C allocator (Eigen allocates its temporaries with malloc, operator new
// ends in malloc too), forwarding to glibc's __libc_* entry points. One successful call of
// malloc / calloc / realloc / memalign / aligned_alloc / posix_memalign counts as one block.
#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <execinfo.h>
#include <unistd.h>

#include "bench/hooks.hpp"

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
}

namespace {
std::atomic<std::int64_t> g_blocks{0};
std::atomic<int> g_trace{0};  // print the stacks of this many more allocations (debugging aid)
thread_local bool t_in_trace = false;
inline void* counted(void* p) {
  if (p) g_blocks.fetch_add(1, std::memory_order_relaxed);
  if (g_trace.load(std::memory_order_relaxed) > 0 && !t_in_trace && g_trace.fetch_sub(1) > 0) {
    t_in_trace = true;
    void* frames[16];
    int n = backtrace(frames, 16);
    static const char sep[] = "---- allocation\n";
    (void)!write(2, sep, sizeof sep - 1);
    backtrace_symbols_fd(frames, n, 2);
    t_in_trace = false;
  }
  return p;
}
}  // namespace

extern "C" {
void* malloc(std::size_t n) { return counted(__libc_malloc(n)); }
void* calloc(std::size_t n, std::size_t s) { return counted(__libc_calloc(n, s)); }
void* realloc(void* p, std::size_t n) { return counted(__libc_realloc(p, n)); }
void* memalign(std::size_t a, std::size_t n) { return counted(__libc_memalign(a, n)); }
void* aligned_alloc(std::size_t a, std::size_t n) { return counted(__libc_memalign(a, n)); }
int posix_memalign(void** out, std::size_t a, std::size_t n) {
  void* p = counted(__libc_memalign(a, n));
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}

namespace suhmo::bench_hooks {
std::int64_t heap_allocations() { return g_blocks.load(std::memory_order_relaxed); }
void trace_allocations(int count) {
  void* frames[2];
  backtrace(frames, 2);  // loads libgcc's unwinder now, not inside a traced allocation
  g_trace.store(count);
}
}  // namespace suhmo::bench_hooks
