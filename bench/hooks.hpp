// Optional parts of the benchmark that only the dedicated `suhmo_bench` executable links (see
// bench/CMakeLists.txt): the counting allocator and the float32-vs-float64 check, which needs
// both precisions of the engine in one program. `suhmo bench` (the CLI, float32 only) sees them as
// weak symbols and reports "not available" when they are absent.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace suhmo::bench_hooks {

/// Heap blocks handed out so far (malloc family and operator new, all threads); -1 when the
/// counting allocator is not linked in.
std::int64_t heap_allocations() __attribute__((weak));
/// Records the call stacks of the next `count` allocations and prints them (stderr, grouped by
/// stack) when the program exits.
void trace_allocations(int count) __attribute__((weak));

struct PrecisionReport {
  double d_loss32 = 0, d_loss64 = 0, g_loss32 = 0, g_loss64 = 0;
  double loss_rel = 0;       ///< max over the two losses of |l32 - l64| / |l64|
  double d_grad_rel = 0;     ///< max_i |g32_i - g64_i| / max_i |g64_i| over the D store
  double g_grad_rel = 0;     ///< the same over the G store
  double d_grad_norm_rel = 0, g_grad_norm_rel = 0;  ///< ||g32 - g64|| / ||g64||
  double param_rel = 0;      ///< max |p32 - p64| / max |p64 - p_init| after the Adam updates
};

/// What one precision's build reports of one benchmark iteration (precision-neutral types).
struct OneIteration {
  double d_loss = 0, g_loss = 0;
  std::vector<double> d_grad, g_grad;        ///< after each step's backward, before Adam
  std::vector<double> g_init, d_init;        ///< weights before the iteration
  std::vector<double> g_after, d_after;      ///< weights after it
};

/// One iteration of the benchmark model in float64 and in float32 from the same weights, data,
/// noise and windows.
PrecisionReport precision_check(int hidden, int batch, std::uint64_t seed) __attribute__((weak));

}  // namespace suhmo::bench_hooks
