// The engine's matrix product: C (+)= alpha op(A) op(B) on row-major, strided operands.
//
// Every GEMM of the ops goes through here rather than through Eigen's operator*, for two reasons:
//  * no heap: Eigen's product evaluator allocates its packing buffers (and, multi-threaded, its
//    parallel bookkeeping) on every call above its 128 KiB stack limit; here they are per-thread
//    buffers that grow once and are reused, so a training step allocates nothing.
//  * threading by size: a product is split across the OpenMP team (along the larger output
//    dimension, each thread running Eigen's single-threaded kernel on its share) only when it is
//    large enough to pay for the fork; small products, and products called from inside a
//    parallel region, run on the calling thread.
// The kernels are Eigen's (gebp with its packing routines), so results are the same as Eigen's
// single-threaded product to rounding.
#pragma once

#include "autograd/real.hpp"

SUHMO_BEGIN
namespace ad {

/// A row-major matrix operand: `rows` x `cols` at `data` with row stride `stride` (>= cols).
/// With `transposed`, the operand used is the transpose of that matrix.
struct GemmOperand {
  const Real* data;
  Index rows, cols, stride;
  bool transposed = false;
  Index op_rows() const { return transposed ? cols : rows; }
  Index op_cols() const { return transposed ? rows : cols; }
};

template <class M>
GemmOperand operand(const M& m, bool transposed = false) {
  return {m.data(), m.rows(), m.cols(), m.outerStride(), transposed};
}

/// C = alpha op(A) op(B) + (accumulate ? C : 0).   C (m,n) row-major with row stride ldc.
void gemm(const GemmOperand& a, const GemmOperand& b, Real* c, Index ldc, bool accumulate, Real alpha = Real(1));

template <class M>
void gemm(const GemmOperand& a, const GemmOperand& b, M&& c, bool accumulate, Real alpha = Real(1)) {
  gemm(a, b, c.data(), c.outerStride(), accumulate, alpha);
}

/// Products below this many flops (2 m n k) run on one thread.
inline constexpr double kGemmParallelFlops = 6.0e6;

}  // namespace ad
SUHMO_END
