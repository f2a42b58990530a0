// A large-product back end of ad::gemm: oneDNN's matmul primitive (Debian libdnnl-dev).
//
// Why: Eigen 3.4's gebp kernel reaches about 60 % of the fp32 peak here (AVX-512, 2 cores),
// oneDNN's JIT brgemm kernels about 80 % (docs/performance.md). It is the default only where the
// build has no AVX-512 kernel of its own (gemm_avx512.hpp, which is as fast on large products and
// allocates nothing); the float64 build and builds without oneDNN (SUHMO_WITH_ONEDNN=OFF) never
// use it: there `onednn_gemm` always declines.
//
// Each distinct product (shapes, strides, transpositions, accumulate, alpha) gets one primitive,
// created the first time it is seen (its kernels are generated then, 0.1-2 ms) and cached per
// thread; the scratchpad is ours, so oneDNN allocates no workspace per call. Inside a
// ConstantOperandScope, a thin product's constant B is kept in the kernel's preferred layout
// from its second use on, as the Eigen path keeps its packed panels (gemm.hpp). oneDNN's
// primitive execution itself still allocates a few small blocks per call (its argument map).
#pragma once

#include <cstddef>

#include "autograd/gemm.hpp"

SUHMO_BEGIN
namespace ad {

/// True when this build can run products through oneDNN.
bool onednn_available();

/// C = alpha op(A) op(B) + (accumulate ? C : 0) through oneDNN. Returns false, having done
/// nothing, when oneDNN is not compiled in or has no kernel for the case.
bool onednn_gemm(const GemmOperand& a, const GemmOperand& b, Real* c, Index ldc, bool accumulate, Real alpha);

/// Primitives this thread has cached, and the bytes of the weights it keeps in a kernel's layout
/// under ConstantOperandScope (tests, benchmarks).
std::size_t onednn_primitive_count();
std::size_t onednn_packed_weight_bytes();

}  // namespace ad
SUHMO_END
