// Why suhmo has its own float32 GEMM kernel: this probe times Debian's BLAS libraries on the
// benchmark's product shapes (as `suhmo_bench --gemm-shapes` does for the engine's back ends) and
// counts the heap blocks each call allocates. Built and run by bench/blas_probe.sh, against
// OpenBLAS (-DPROBE_OPENBLAS) or BLIS (-DPROBE_BLIS); not part of the CMake build.
#include <cblas.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#ifdef PROBE_BLIS
#include <blis.h>
#endif

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_memalign(std::size_t, std::size_t);
namespace {
std::atomic<long> g_blocks{0};
}
// Every block either library takes comes through one of these.
extern "C" void* malloc(std::size_t n) {
  g_blocks.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
extern "C" int posix_memalign(void** out, std::size_t a, std::size_t n) {
  g_blocks.fetch_add(1, std::memory_order_relaxed);
  *out = __libc_memalign(a, n);
  return *out ? 0 : 12;
}

int main() {
#ifdef PROBE_BLIS
  bli_thread_set_num_threads(2);
  const char* name = "BLIS";
#else
  openblas_set_num_threads(2);
  const char* name = "OpenBLAS";
#endif
  struct Shape {
    int m, n, k;
    bool ta, tb;
  };
  const Shape shapes[] = {{120, 4096, 1024, false, true}, {120, 1024, 4096, false, false}, {32, 4096, 1024, false, true},
                          {4800, 4096, 1024, false, true}, {4800, 1024, 4096, false, false}, {4096, 1024, 4800, true, false},
                          {4800, 256, 408, false, true},  {256, 408, 4800, true, false}};
  std::printf("| %s: m x n x k | op(A), op(B) | GFLOP/s | blocks/call |\n|---|---|---|---|\n", name);
  for (const Shape& s : shapes) {
    std::vector<float> a(static_cast<std::size_t>(s.m) * s.k, 0.5f), b(static_cast<std::size_t>(s.k) * s.n, 0.25f),
        c(static_cast<std::size_t>(s.m) * s.n);
    const int lda = s.ta ? s.m : s.k, ldb = s.tb ? s.k : s.n;
    auto product = [&] {
      cblas_sgemm(CblasRowMajor, s.ta ? CblasTrans : CblasNoTrans, s.tb ? CblasTrans : CblasNoTrans, s.m, s.n, s.k, 1.0f, a.data(), lda,
                  b.data(), ldb, 0.0f, c.data(), s.n);
    };
    const double flops = 2.0 * s.m * s.n * s.k;
    const int calls = std::max(3, static_cast<int>(2e10 / flops / 4));
    double best = 0, blocks = 0;
    for (int round = 0; round < 4; ++round) {
      product();
      const long before = g_blocks.load();
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < calls; ++i) product();
      const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      best = std::max(best, flops * calls / sec / 1e9);
      blocks = static_cast<double>(g_blocks.load() - before) / calls;
    }
    std::printf("| %d x %d x %d | %s, %s | %.1f | %.1f |\n", s.m, s.n, s.k, s.ta ? "T" : "N", s.tb ? "T" : "N", best, blocks);
  }
}
