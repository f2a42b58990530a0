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
// Which kernels run a product (GemmBackend below): small products, and every product of the
// float64 build, run on Eigen's (gebp with its packing routines), so their results are Eigen's
// single-threaded product to rounding. In the float32 build the large products go to the
// project's own AVX-512 kernel (gemm_avx512.hpp) where the build targets AVX-512, else to oneDNN
// (gemm_onednn.hpp) when it is linked in; both are about 1.3x faster than Eigen's here.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <span>
#include <string>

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

/// The kernels of the large products: those of at least kLargeProductFlops flops whose three
/// sizes are all at least kLargeProductMinExtent. The rest run on Eigen's kernel, as do the large
/// ones with `eigen` chosen. oneDNN only takes products outside parallel regions (its primitives
/// are made for the whole team); the AVX-512 kernel takes nested ones too, on the calling thread.
enum class GemmBackend {
  eigen,   ///< Eigen 3.4's gebp kernel (always available)
  onednn,  ///< oneDNN's matmul primitive (float32 build with SUHMO_WITH_ONEDNN; allocates per call)
  avx512,  ///< autograd/gemm_avx512.cpp (float32 build compiled for AVX-512F)
};
inline constexpr double kLargeProductFlops = 1.0e6;
inline constexpr Index kLargeProductMinExtent = 8;

/// The back end in use. Default: avx512 where compiled in, else onednn where linked in, else eigen.
GemmBackend gemm_backend();
/// Chooses the back end (tests, benchmarks' A/B runs); one this build lacks throws std::invalid_argument.
void set_gemm_backend(GemmBackend backend);
/// True when this build can use `backend`.
bool gemm_backend_available(GemmBackend backend);
/// "eigen", "onednn", "avx512"; parse_gemm_backend throws std::invalid_argument on other names.
const char* gemm_backend_name(GemmBackend backend);
GemmBackend parse_gemm_backend(const std::string& name);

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

/// Within this scope the calling thread promises that the memory it names does not change (a
/// training step's weights between its forward pass and its optimiser step). A product whose right
/// operand lies in that memory, with at most 256 rows (a thin product, where packing costs about
/// as much as the arithmetic), and whose operand is used a second time in the scope then keeps
/// the operand in Eigen's packed panel format and reuses it: the G's 40 recurrent steps pack each
/// weight once instead of 40 times, forward and backward. Packing is a pure copy, so results are
/// those of the unpacked product (same kernel; the sums over k split at the same block edges when
/// the blocking agrees, and otherwise differ by rounding only).
///
/// With the avx512 or onednn back end the same products keep their operand in that kernel's
/// layout instead (gemm_avx512.hpp, gemm_onednn.hpp), under the same rules.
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
