#include "autograd/gemm.hpp"

#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstdlib>
#include <new>
#include <stdexcept>

SUHMO_BEGIN
namespace ad {

namespace {

/// Per-thread packing buffers, grown on demand and kept (64-byte aligned).
struct PackBuffers {
  Real* a = nullptr;
  Real* b = nullptr;
  std::size_t a_size = 0, b_size = 0;
  ~PackBuffers() {
    std::free(a);
    std::free(b);
  }
  static Real* grow(Real*& p, std::size_t& have, std::size_t need) {
    if (need <= have) return p;
    // Geometric growth from 1 MiB: a few reallocations early in a run, none in steady state.
    need = std::max({need, 2 * have, std::size_t(1) << 18});
    std::free(p);
    std::size_t bytes = (need * sizeof(Real) + 63) / 64 * 64;
    p = static_cast<Real*>(std::aligned_alloc(64, bytes));
    if (p == nullptr) throw std::bad_alloc();
    have = need;
    return p;
  }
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
    this->m_blockA = PackBuffers::grow(pb.a, pb.a_size, static_cast<std::size_t>(this->m_kc * this->m_mc));
    this->m_blockB = PackBuffers::grow(pb.b, pb.b_size, static_cast<std::size_t>(this->m_kc * this->m_nc));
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

}  // namespace

void gemm(const GemmOperand& A, const GemmOperand& B, Real* c, Index ldc, bool accumulate, Real alpha) {
  const Index m = A.op_rows(), n = B.op_cols(), k = A.op_cols();
  if (B.op_rows() != k) throw std::invalid_argument("gemm: inner sizes differ");
  if (!accumulate)
    for (Index i = 0; i < m; ++i) std::fill(c + i * ldc, c + i * ldc + n, Real(0));
  if (m == 0 || n == 0 || k == 0) return;
  const double flops = 2.0 * static_cast<double>(m) * static_cast<double>(n) * static_cast<double>(k);
  const int threads = omp_in_parallel() ? 1 : omp_get_max_threads();
  if (threads <= 1 || flops < kGemmParallelFlops) {
    serial(A, B, 0, m, 0, n, c, ldc, alpha);
    return;
  }
  // Split the larger output dimension into one contiguous share per thread, in multiples of 16
  // (a SIMD register of floats), so every share keeps full-width kernels.
  const bool split_n = n >= m;
  const Index extent = split_n ? n : m;
  const int parts = static_cast<int>(std::min<Index>(threads, std::max<Index>(1, extent / 16)));
#pragma omp parallel num_threads(parts)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    const Index per = (extent / nt + 15) / 16 * 16;
    const Index lo = std::min<Index>(extent, t * per), hi = t + 1 == nt ? extent : std::min<Index>(extent, lo + per);
    if (split_n)
      serial(A, B, 0, m, lo, hi, c, ldc, alpha);
    else
      serial(A, B, lo, hi, 0, n, c, ldc, alpha);
  }
}

}  // namespace ad
SUHMO_END
