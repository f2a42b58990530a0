// The large-product back end of ad::gemm: oneDNN's matmul primitive (Debian libdnnl-dev).
//
// Why a second kernel: on the machine this project is measured on (AVX-512, 2 cores) Eigen 3.4's
// gebp kernel reaches about 50 % of the fp32 peak, oneDNN's JIT brgemm kernels about 80-90 %
// (docs/performance.md). The float64 build, and builds without oneDNN (SUHMO_WITH_ONEDNN=OFF),
// have no such back end: there `onednn_gemm` always declines and Eigen does every product.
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

/// Which kernel family runs the products that are large enough to be worth threading.
enum class GemmBackend { eigen, onednn };

/// The back end in use: onednn when compiled in (float32 build with oneDNN), else eigen.
GemmBackend gemm_backend();
/// Chooses the back end (benchmarks' A/B runs); asking for onednn where it is not compiled in
/// throws std::invalid_argument.
void set_gemm_backend(GemmBackend backend);
/// RAII: the back end set for a scope, the previous one restored on exit (tests).
class GemmBackendScope {
 public:
  explicit GemmBackendScope(GemmBackend backend) : saved_(gemm_backend()) { set_gemm_backend(backend); }
  ~GemmBackendScope() { set_gemm_backend(saved_); }
  GemmBackendScope(const GemmBackendScope&) = delete;
  GemmBackendScope& operator=(const GemmBackendScope&) = delete;

 private:
  GemmBackend saved_;
};

/// True when this build can run products through oneDNN.
bool onednn_available();

/// C = alpha op(A) op(B) + (accumulate ? C : 0) through oneDNN. Returns false, having done
/// nothing, when the back end is off or not compiled in, or oneDNN has no kernel for the case.
bool onednn_gemm(const GemmOperand& a, const GemmOperand& b, Real* c, Index ldc, bool accumulate, Real alpha);

/// Primitives this thread has cached, and the bytes of the weights it keeps in a kernel's layout
/// under ConstantOperandScope (tests, benchmarks).
std::size_t onednn_primitive_count();
std::size_t onednn_packed_weight_bytes();

}  // namespace ad
SUHMO_END
