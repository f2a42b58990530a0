// The float32 build's own matrix-product kernel for AVX-512 machines (autograd/gemm_avx512.cpp).
//
// Why a hand-written kernel when Debian has BLAS libraries: ad::gemm promises that a training
// step allocates nothing, and on this project's machine (2 cores, AVX-512, fp32 peak ~420-450
// GFLOP/s) no packaged library is both allocation-free per call and as fast (docs/performance.md,
// "The GEMM back ends on the iteration's product shapes"): oneDNN 2.6's matmul allocates its
// argument map on every execution (300-410 GFLOP/s), OpenBLAS 0.3.21 one block per call
// (140-210), BLIS 0.9 nothing but reaches only 40-70, Eigen 3.4's kernel 235-280; this one
// 300-390. It is compiled where the compiler targets AVX-512F (-march=native on such a machine);
// elsewhere gemm_backend_available(GemmBackend::avx512) is false and ad::gemm uses oneDNN or Eigen.
#pragma once

#include "autograd/aligned_buffer.hpp"
#include "autograd/gemm.hpp"
#include "autograd/real.hpp"

// Float32 only: the float64 build (gradient checks) keeps Eigen's kernels.
#define SUHMO_AVX512_GEMM_FOR_float 1
#define SUHMO_AVX512_GEMM_FOR_double 0
#define SUHMO_AVX512_GEMM_FOR(real) SUHMO_AVX512_GEMM_FOR_##real
#define SUHMO_AVX512_GEMM_FOR_REAL(real) SUHMO_AVX512_GEMM_FOR(real)
#if defined(__AVX512F__) && SUHMO_AVX512_GEMM_FOR_REAL(SUHMO_REAL)
#define SUHMO_HAVE_AVX512_GEMM 1
#else
#define SUHMO_HAVE_AVX512_GEMM 0
#endif

SUHMO_BEGIN
namespace ad {

#if SUHMO_HAVE_AVX512_GEMM

/// A right operand op(B) (k x n) kept in the kernel's panel layout, for products that reuse it
/// (ConstantOperandScope in gemm.hpp). Packing is a copy, so products from it equal products from B.
class KeptPanels {
 public:
  /// Lays op(B) out in panels (on the OpenMP team when `parallel`); grows the buffer if needed.
  void pack(const GemmOperand& b, bool parallel);
  /// Where the panel of columns j0.. (j0 a multiple of the panel width) reaches depth p0. Each
  /// panel holds op(B)'s whole depth (k x width floats), so the next panel starts k x width on.
  const float* panels(Index p0, Index j0) const;
  std::size_t bytes() const { return storage_.bytes(); }

 private:
  AlignedBuffer<float> storage_;
  Index k_ = 0, n_ = 0;
};

/// C (m,n) = alpha op(A) op(B) + (accumulate ? C : 0) on `threads` threads (1 inside a parallel
/// region), with op(B) read from `packed_b` when it is given (it must hold B's current values).
/// Allocation-free once its per-thread buffers have grown to the largest product seen.
void avx512_gemm(const GemmOperand& a, const GemmOperand& b, const KeptPanels* packed_b, float* c, Index ldc, bool accumulate,
                 float alpha, int threads);

#endif

}  // namespace ad
SUHMO_END
