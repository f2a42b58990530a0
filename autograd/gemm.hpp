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
// single-threaded product to rounding; in the float32 build the large products go to oneDNN
// instead (gemm_onednn.hpp), whose kernels are about 1.7x faster on large shapes here.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <span>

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

/// In the float32 build with oneDNN (autograd/gemm_onednn.hpp), products of at least this many
/// flops whose three sizes are all at least kOnednnMinExtent run on oneDNN's kernels; the rest
/// (and every product inside a parallel region) on Eigen's, as described above.
inline constexpr double kOnednnMinFlops = 1.0e6;
inline constexpr Index kOnednnMinExtent = 8;

/// Within this scope the calling thread promises that the memory it names does not change (a
/// training step's weights between its forward pass and its optimiser step). A product whose right
/// operand lies in that memory, with at most 256 rows (a thin product, where packing costs about
/// as much as the arithmetic), and whose operand is used a second time in the scope then keeps
/// the operand in Eigen's packed panel format and reuses it: the G's 40 recurrent steps pack each
/// weight once instead of 40 times, forward and backward. Packing is a pure copy, so results are
/// those of the unpacked product (same kernel; the sums over k split at the same block edges when
/// the blocking agrees, and otherwise differ by rounding only).
///
/// In the float32 build with oneDNN the same products keep their operand in the layout oneDNN's
/// kernel asks for instead (gemm_onednn.hpp), under the same rules.
///
/// The promise is checked where it can be: nn::Adam::step throws when a scope covers its store.
/// Writing to the memory by other means inside the scope gives stale products. Scopes nest; the
/// packed copies are kept (not freed) between scopes, so steady-state steps allocate nothing, and
/// a copy unused for kPackedOperandLifetime scopes is released.
class ConstantOperandScope {
 public:
  explicit ConstantOperandScope(std::initializer_list<std::span<const Real>> constant_memory);
  ~ConstantOperandScope();
  ConstantOperandScope(const ConstantOperandScope&) = delete;
  ConstantOperandScope& operator=(const ConstantOperandScope&) = delete;

 private:
  std::size_t ranges_added_;
};

/// Outermost scopes a packed copy survives unused. Long, because some operands are thin only now
/// and then (a discriminator's input weight on a short window): releasing and re-creating their
/// copies would allocate in steady state.
inline constexpr long kPackedOperandLifetime = 256;

/// Products with more rows than this amortise their own packing (its cost relative to the
/// arithmetic falls as 1/m), so they neither use nor create a kept copy: it would cost memory
/// for a gain of a few percent at most.
inline constexpr Index kThinProductRows = 256;

/// True when an open ConstantOperandScope of this thread covers any of [data, data + size).
bool declared_constant(const Real* data, std::size_t size);

/// The serial number of this thread's outermost open ConstantOperandScope (a new one per
/// outermost scope, counting from 1), or 0 outside every scope. A kept copy made under one serial
/// is stale under any other.
std::int64_t open_constant_scope();

/// Packed copies this thread holds between scopes, and their size in bytes (tests, benchmarks).
std::size_t packed_operand_count();
std::size_t packed_operand_bytes();

}  // namespace ad
SUHMO_END
