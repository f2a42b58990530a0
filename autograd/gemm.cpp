#include "autograd/gemm.hpp"

#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "autograd/aligned_buffer.hpp"
#include "autograd/gemm_avx512.hpp"
#include "autograd/gemm_onednn.hpp"
#include "autograd/parallel.hpp"

SUHMO_BEGIN
namespace ad {

namespace {

/// Thread t's contiguous share [lo, hi) of `extent` output rows or columns among nt threads, in
/// multiples of 16 (a SIMD register of floats), so every share keeps full-width kernels.
std::pair<Index, Index> thread_share(Index extent, int t, int nt) {
  const Index per = (extent / nt + 15) / 16 * 16;
  const Index lo = std::min<Index>(extent, t * per), hi = t + 1 == nt ? extent : std::min<Index>(extent, lo + per);
  return {lo, hi};
}

/// Per-thread packing buffers, grown on demand and kept.
struct PackBuffers {
  AlignedBuffer<Real> a, b;
};

PackBuffers& pack_buffers() {
  thread_local PackBuffers b;
  return b;
}

/// Eigen's blocking descriptor over our own buffers.
class Blocking : public Eigen::internal::level3_blocking<Real, Real> {
 public:
  // For a row-major result Eigen computes the transposed (column-major) product, whose rows are
  // our n and whose columns are our m: mc blocks n, nc blocks m.
  Blocking(Index m, Index n, Index k) {
    this->m_kc = k;
    this->m_mc = n;
    this->m_nc = m;
    Eigen::internal::computeProductBlockingSizes<Real, Real, 1>(this->m_kc, this->m_mc, this->m_nc, Index(1));
    PackBuffers& pb = pack_buffers();
    this->m_blockA = pb.a.grow(static_cast<std::size_t>(this->m_kc * this->m_mc));
    this->m_blockB = pb.b.grow(static_cast<std::size_t>(this->m_kc * this->m_nc));
  }
};

template <int AOrder, int BOrder>
void kernel(Index m, Index n, Index k, const Real* a, Index lda, const Real* b, Index ldb, Real* c, Index ldc, Real alpha) {
  Blocking blocking(m, n, k);
  Eigen::internal::general_matrix_matrix_product<Index, Real, AOrder, false, Real, BOrder, false, Eigen::RowMajor, 1>::run(
      m, n, k, a, lda, b, ldb, c, 1, ldc, alpha, blocking, nullptr);
}

/// C (m,n) += alpha op(A) op(B) on the calling thread.
void serial(const GemmOperand& A, const GemmOperand& B, Index m0, Index m1, Index n0, Index n1, Real* c, Index ldc, Real alpha) {
  const Index m = m1 - m0, n = n1 - n0, k = A.op_cols();
  if (m <= 0 || n <= 0) return;
  // Row-major A (m,k): element (i,p) at a[i*lda + p]; op(A) = A^T of a stored (k,m) matrix is
  // column-major with the same stride.
  const Real* a = A.transposed ? A.data + m0 : A.data + m0 * A.stride;
  const Real* b = B.transposed ? B.data + n0 * B.stride : B.data + n0;
  Real* cc = c + m0 * ldc + n0;
  constexpr int R = Eigen::RowMajor, C = Eigen::ColMajor;
  if (!A.transposed && !B.transposed)
    kernel<R, R>(m, n, k, a, A.stride, b, B.stride, cc, ldc, alpha);
  else if (!A.transposed && B.transposed)
    kernel<R, C>(m, n, k, a, A.stride, b, B.stride, cc, ldc, alpha);
  else if (A.transposed && !B.transposed)
    kernel<C, R>(m, n, k, a, A.stride, b, B.stride, cc, ldc, alpha);
  else
    kernel<C, C>(m, n, k, a, A.stride, b, B.stride, cc, ldc, alpha);
}

// ---- Reused packed operands (ConstantOperandScope) ----
//
// Eigen computes a row-major C = op(A) op(B) as the column-major C^T = op(B)^T op(A)^T, so its
// "lhs", the operand it packs into mr-row panels, is our B (a weight in x W^T and in dY W), and
// its "rhs" is our A. The code below runs Eigen's blocked loop itself, with the lhs blocks taken
// from a packed copy that outlives the call.

namespace ei = Eigen::internal;
using Traits = ei::gebp_traits<Real, Real>;
template <int Order>
using ConstMapper = ei::const_blas_data_mapper<Real, Index, Order>;
using ResMapper = ei::blas_data_mapper<Real, Index, Eigen::ColMajor, Eigen::Unaligned, 1>;

/// One right operand in packed form. For the Eigen kernel: blocks of mc rows (of op(B)^T, i.e.
/// columns of C) by kc of depth; for the AVX-512 kernel: its panels.
struct PackedOperand {
  const Real* data;
  Index rows, cols, stride;
  bool transposed;
  GemmBackend format;  // the kernel whose layout this copy is in (eigen or avx512)
  Index n = 0, k = 0, mc = 0, kc = 0;
  std::vector<std::size_t> offsets;  // start of block (b, d) at offsets[b * depth_blocks() + d]
  AlignedBuffer<Real> packed;
  int uses = 0;        // in the current scope
  bool ready = false;  // `packed` holds this scope's values
  std::int64_t last_scope = 0;

#if SUHMO_HAVE_AVX512_GEMM
  KeptPanels panels;
#endif

  PackedOperand(const GemmOperand& b, GemmBackend format)
      : data(b.data), rows(b.rows), cols(b.cols), stride(b.stride), transposed(b.transposed), format(format) {}
  PackedOperand(const PackedOperand&) = delete;
  PackedOperand& operator=(const PackedOperand&) = delete;
  bool is(const GemmOperand& b, GemmBackend f) const {
    return data == b.data && rows == b.rows && cols == b.cols && stride == b.stride && transposed == b.transposed && format == f;
  }
  std::size_t bytes() const {
#if SUHMO_HAVE_AVX512_GEMM
    if (format == GemmBackend::avx512) return panels.bytes();
#endif
    return packed.bytes();
  }
  Index row_blocks() const { return (n + mc - 1) / mc; }
  Index depth_blocks() const { return (k + kc - 1) / kc; }
  const Real* block(Index b, Index d) const { return packed.data() + offsets[static_cast<std::size_t>(b * depth_blocks() + d)]; }
};

struct ConstantOperands {
  std::vector<std::span<const Real>> ranges;
  std::vector<std::unique_ptr<PackedOperand>> entries;
  std::int64_t scope = 0;  // serial number of the outermost scope, open or last closed
  int depth = 0;

  bool covers(const Real* p, std::size_t size) const {
    for (const std::span<const Real>& r : ranges)
      if (p < r.data() + r.size() && r.data() < p + size) return true;
    return false;
  }
};

ConstantOperands& constant_operands() {
  thread_local ConstantOperands c;
  return c;
}

/// The packed operand to use for op(B), or null for the ordinary path: outside any scope, for
/// memory not declared constant, for products with many rows, and on an operand's first use in
/// a scope (a weight used once gains nothing from a kept copy, so it costs no memory).
PackedOperand* reusable_operand(const GemmOperand& b, Index m, GemmBackend format) {
  ConstantOperands& c = constant_operands();
  if (c.depth == 0 || m > kThinProductRows) return nullptr;
  const std::size_t extent = static_cast<std::size_t>((b.rows - 1) * b.stride + b.cols);
  if (!c.covers(b.data, extent)) return nullptr;
  PackedOperand* entry = nullptr;
  for (const std::unique_ptr<PackedOperand>& e : c.entries)
    if (e->is(b, format)) entry = e.get();
  if (entry == nullptr) entry = c.entries.emplace_back(std::make_unique<PackedOperand>(b, format)).get();
  entry->last_scope = c.scope;
  return ++entry->uses >= 2 || entry->ready ? entry : nullptr;
}

template <int LhsOrder>
void pack_block(const PackedOperand& p, Index b, Index d, Real* dst) {
  const Index i2 = b * p.mc, k2 = d * p.kc;
  const Index mc = std::min(p.mc, p.n - i2), kc = std::min(p.kc, p.k - k2);
  ei::gemm_pack_lhs<Real, Index, ConstMapper<LhsOrder>, Traits::mr, Traits::LhsProgress, typename Traits::LhsPacket4Packing, LhsOrder>
      pack;
  pack(dst, ConstMapper<LhsOrder>(p.data, p.stride).getSubMapper(i2, k2), kc, mc);
}

/// Chooses the blocking, lays the blocks out (each 64-byte aligned: the kernel's panel loads are
/// aligned) and packs them, in parallel over blocks when `threads` > 1.
template <int LhsOrder>
void pack_operand(PackedOperand& p, Index m, Index n, Index k, int threads) {
  Index kc = k, mc = n, nc = m;
  ei::computeProductBlockingSizes<Real, Real>(kc, mc, nc, Index(1));
  // Enough row blocks that the whole team can split them later (this call may be a small one on
  // one thread, the next a large one), in whole mr-row panels.
  const Index team = std::max(1, omp_get_max_threads());
  const Index share = ((n + team - 1) / team + Traits::mr - 1) / Traits::mr * Traits::mr;
  p.n = n;
  p.k = k;
  p.kc = kc;
  p.mc = std::max<Index>(1, std::min(mc, share));
  const Index blocks = p.row_blocks() * p.depth_blocks();
  constexpr std::size_t kAlign = 64 / sizeof(Real);
  p.offsets.resize(static_cast<std::size_t>(blocks));
  std::size_t total = 0;
  for (Index b = 0; b < p.row_blocks(); ++b)
    for (Index d = 0; d < p.depth_blocks(); ++d) {
      p.offsets[static_cast<std::size_t>(b * p.depth_blocks() + d)] = total;
      const std::size_t size = static_cast<std::size_t>(std::min(p.mc, n - b * p.mc) * std::min(p.kc, k - d * p.kc));
      total += (size + kAlign - 1) / kAlign * kAlign;
    }
  Real* packed = p.packed.fit(total);
  parallel_for(blocks, threads > 1, [&](Index i) {
    const Index b = i / p.depth_blocks(), d = i % p.depth_blocks();
    pack_block<LhsOrder>(p, b, d, packed + p.offsets[static_cast<std::size_t>(i)]);
  });
  p.ready = true;
}

/// C^T[rows of blocks b0..b1, columns j0..j1] += alpha * packed op(B)^T * op(A)^T, on the calling thread.
template <int RhsOrder>
void packed_share(const PackedOperand& p, const GemmOperand& A, Index b0, Index b1, Index j0, Index j1, Real* c, Index ldc,
                  Real alpha) {
  if (b0 >= b1 || j0 >= j1) return;
  Index kc = p.kc, mc = p.mc, nc = j1 - j0;
  ei::computeProductBlockingSizes<Real, Real>(kc, mc, nc, Index(1));
  nc = std::max<Index>(Traits::nr, std::min(nc, j1 - j0));
  Real* block_b = pack_buffers().b.grow(static_cast<std::size_t>(p.kc * nc));
  const ConstMapper<RhsOrder> rhs(A.data, A.stride);
  const ResMapper res(c, ldc);
  ei::gemm_pack_rhs<Real, Index, ConstMapper<RhsOrder>, Traits::nr, RhsOrder> pack_rhs;
  ei::gebp_kernel<Real, Real, Index, ResMapper, Traits::mr, Traits::nr, false, false> gebp;
  for (Index d = 0; d < p.depth_blocks(); ++d) {
    const Index k2 = d * p.kc, actual_kc = std::min(p.kc, p.k - k2);
    for (Index j2 = j0; j2 < j1; j2 += nc) {
      const Index actual_nc = std::min(j2 + nc, j1) - j2;
      pack_rhs(block_b, rhs.getSubMapper(k2, j2), actual_kc, actual_nc);
      for (Index b = b0; b < b1; ++b) {
        const Index i2 = b * p.mc, actual_mc = std::min(p.mc, p.n - i2);
        gebp(res.getSubMapper(i2, j2), p.block(b, d), block_b, actual_mc, actual_kc, actual_nc, alpha);
      }
    }
  }
}

/// C (m,n) += alpha op(A) op(B) with op(B) from its packed copy (packed now if it is not yet).
void packed_product(PackedOperand& p, const GemmOperand& A, const GemmOperand& B, Real* c, Index ldc, Real alpha, int threads) {
  const Index m = A.op_rows(), n = B.op_cols(), k = A.op_cols();
  if (!p.ready) {
    if (B.transposed)
      pack_operand<Eigen::RowMajor>(p, m, n, k, threads);
    else
      pack_operand<Eigen::ColMajor>(p, m, n, k, threads);
  }
  auto share = [&](Index b0, Index b1, Index j0, Index j1) {
    if (A.transposed)
      packed_share<Eigen::RowMajor>(p, A, b0, b1, j0, j1, c, ldc, alpha);
    else
      packed_share<Eigen::ColMajor>(p, A, b0, b1, j0, j1, c, ldc, alpha);
  };
  if (threads <= 1) {
    share(0, p.row_blocks(), 0, m);
    return;
  }
  // As in the unpacked path, split the larger output dimension: C's columns by whole row blocks
  // of the packed operand, or C's rows in multiples of 16.
  const bool split_n = n >= m && p.row_blocks() > 1;
  const Index extent = split_n ? p.row_blocks() : m;
  const int parts = static_cast<int>(std::min<Index>(threads, split_n ? extent : std::max<Index>(1, extent / 16)));
  if (parts <= 1) {  // no one-thread team: libgomp allocates one per region (autograd/parallel.hpp)
    share(0, p.row_blocks(), 0, m);
    return;
  }
#pragma omp parallel num_threads(parts)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    if (split_n) {
      share(extent * t / nt, extent * (t + 1) / nt, 0, m);
    } else {
      const auto [lo, hi] = thread_share(extent, t, nt);
      share(0, p.row_blocks(), lo, hi);
    }
  }
}

#if SUHMO_HAVE_AVX512_GEMM
/// The AVX-512 kernel, with op(B) from its kept panels when B is reusable (packed now if need be).
void avx512_product(const GemmOperand& A, const GemmOperand& B, Real* c, Index ldc, bool accumulate, Real alpha, bool nested) {
  const int threads = nested ? 1 : omp_get_max_threads();
  PackedOperand* kept = nested ? nullptr : reusable_operand(B, A.op_rows(), GemmBackend::avx512);
  if (kept && !kept->ready) {
    kept->panels.pack(B, threads > 1);
    kept->ready = true;
  }
  avx512_gemm(A, B, kept ? &kept->panels : nullptr, c, ldc, accumulate, alpha, threads);
}
#endif

constexpr bool kAvx512CompiledIn = SUHMO_HAVE_AVX512_GEMM;

std::atomic<GemmBackend>& backend_setting() {
  static std::atomic<GemmBackend> backend{kAvx512CompiledIn    ? GemmBackend::avx512
                                          : onednn_available() ? GemmBackend::onednn
                                                               : GemmBackend::eigen};
  return backend;
}

}  // namespace

bool gemm_backend_available(GemmBackend backend) {
  switch (backend) {
    case GemmBackend::eigen: return true;
    case GemmBackend::onednn: return onednn_available();
    case GemmBackend::avx512: return kAvx512CompiledIn;
  }
  return false;
}

GemmBackend gemm_backend() { return backend_setting().load(std::memory_order_relaxed); }

void set_gemm_backend(GemmBackend backend) {
  if (!gemm_backend_available(backend))
    throw std::invalid_argument(std::string("gemm back end '") + gemm_backend_name(backend) +
                                "' is not compiled into this build (avx512: float32 built for AVX-512F; onednn: float32 with SUHMO_WITH_ONEDNN=ON)");
  backend_setting().store(backend, std::memory_order_relaxed);
}

const char* gemm_backend_name(GemmBackend backend) {
  switch (backend) {
    case GemmBackend::eigen: return "eigen";
    case GemmBackend::onednn: return "onednn";
    case GemmBackend::avx512: return "avx512";
  }
  return "?";
}

GemmBackend parse_gemm_backend(const std::string& name) {
  for (GemmBackend b : {GemmBackend::eigen, GemmBackend::onednn, GemmBackend::avx512})
    if (name == gemm_backend_name(b)) return b;
  throw std::invalid_argument("gemm back end '" + name + "': expected avx512, onednn or eigen");
}

void gemm(const GemmOperand& A, const GemmOperand& B, Real* c, Index ldc, bool accumulate, Real alpha) {
  const Index m = A.op_rows(), n = B.op_cols(), k = A.op_cols();
  if (B.op_rows() != k) throw std::invalid_argument("gemm: inner sizes differ");
  const double flops = 2.0 * static_cast<double>(m) * static_cast<double>(n) * static_cast<double>(k);
  const bool nested = omp_in_parallel();
  if (flops >= kLargeProductFlops && std::min({m, n, k}) >= kLargeProductMinExtent) {
    const GemmBackend backend = gemm_backend();
#if SUHMO_HAVE_AVX512_GEMM
    if (backend == GemmBackend::avx512) {
      avx512_product(A, B, c, ldc, accumulate, alpha, nested);
      return;
    }
#endif
    if (backend == GemmBackend::onednn && !nested && onednn_gemm(A, B, c, ldc, accumulate, alpha)) return;
  }
  if (!accumulate)
    for (Index i = 0; i < m; ++i) std::fill(c + i * ldc, c + i * ldc + n, Real(0));
  if (m == 0 || n == 0 || k == 0) return;
  const int threads = nested ? 1 : omp_get_max_threads();
  // Inside a parallel region two threads could race to pack the same operand: no reuse there.
  if (PackedOperand* packed = nested ? nullptr : reusable_operand(B, m, GemmBackend::eigen)) {
    packed_product(*packed, A, B, c, ldc, alpha, flops < kGemmParallelFlops ? 1 : threads);
    return;
  }
  if (threads <= 1 || flops < kGemmParallelFlops) {
    serial(A, B, 0, m, 0, n, c, ldc, alpha);
    return;
  }
  // Split the larger output dimension into one contiguous share per thread.
  const bool split_n = n >= m;
  const Index extent = split_n ? n : m;
  const int parts = static_cast<int>(std::min<Index>(threads, std::max<Index>(1, extent / 16)));
#pragma omp parallel num_threads(parts)
  {
    const auto [lo, hi] = thread_share(extent, omp_get_thread_num(), omp_get_num_threads());
    if (split_n)
      serial(A, B, 0, m, lo, hi, c, ldc, alpha);
    else
      serial(A, B, lo, hi, 0, n, c, ldc, alpha);
  }
}

ConstantOperandScope::ConstantOperandScope(std::initializer_list<std::span<const Real>> constant_memory) {
  ConstantOperands& c = constant_operands();
  if (c.depth++ == 0) ++c.scope;
  ranges_added_ = constant_memory.size();
  c.ranges.insert(c.ranges.end(), constant_memory.begin(), constant_memory.end());
}

ConstantOperandScope::~ConstantOperandScope() {
  ConstantOperands& c = constant_operands();
  c.ranges.resize(c.ranges.size() - ranges_added_);
  if (--c.depth > 0) return;
  // The promise ends here: every packed copy is stale from now on.
  std::erase_if(c.entries, [&](const std::unique_ptr<PackedOperand>& e) { return c.scope - e->last_scope >= kPackedOperandLifetime; });
  for (const std::unique_ptr<PackedOperand>& e : c.entries) {
    e->ready = false;
    e->uses = 0;
  }
}

bool declared_constant(const Real* data, std::size_t size) { return constant_operands().covers(data, size); }

std::int64_t open_constant_scope() {
  const ConstantOperands& c = constant_operands();
  return c.depth > 0 ? c.scope : 0;
}

std::size_t packed_operand_count() {
  const auto& e = constant_operands().entries;
  return static_cast<std::size_t>(std::count_if(e.begin(), e.end(), [](const auto& p) { return p->bytes() > 0; }));
}

std::size_t packed_operand_bytes() {
  std::size_t bytes = 0;
  for (const auto& p : constant_operands().entries) bytes += p->bytes();
  return bytes;
}

}  // namespace ad
SUHMO_END
