// The float32 products' own AVX-512 kernel (gemm_avx512.hpp): Goto/BLIS blocking, one register
// tile, no heap in steady state.
//
// The loops, outermost first, for C (m,n) += alpha op(A) op(B) on one thread's share of C:
//   pc: depth blocks of kKc          op(B)'s kc x n slice is packed into kNr-column panels (kept
//                                    panels, already packed, use depth blocks of kKeptKc)
//   ic: row blocks of kMc            op(A)'s mc x kc block is packed into kMr-row panels (in L2)
//   jr: kNr-column panels of B       this panel, kc x kNr, stays in L1 while ...
//   ir: kMr-row panels of A          ... the micro-kernel runs over every A panel of the block
// The micro-kernel keeps a kMr x kNr tile of C in 24 of the 32 zmm registers: per step of depth
// it loads 2 vectors of the B panel, broadcasts kMr values of the A panel, and issues 24 FMAs.
// Panels are zero-padded to full width, so the kernel never branches on edges; only the C tile's
// loads and stores are masked (columns) and cut (rows).
#include "autograd/gemm_avx512.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <utility>

#include "autograd/parallel.hpp"

#if SUHMO_HAVE_AVX512_GEMM
#include <immintrin.h>
#endif

SUHMO_BEGIN
namespace ad {

#if SUHMO_HAVE_AVX512_GEMM

namespace {

constexpr Index kMr = 12;   // rows of the register tile (broadcast operand)
constexpr Index kNr = 32;   // columns: two zmm of floats
constexpr Index kKc = 256;  // depth block: a B panel is kKc x kNr x 4 B = 32 KiB (L1 48 KiB)
constexpr Index kMc = 144;  // row block: an A block is kMc x kKc x 4 B = 144 KiB (L2)
// With B's kept panels (thin products: at most kThinProductRows rows), depth blocks are 4x
// longer: C's tile is then loaded and stored a quarter as often. C of a thin product is too wide
// for L2 (120 x 2048 floats per thread at H=1024), so each extra pass over it costs a trip to L3,
// while the A block (<= 256 x 1024 floats) and one B panel (1024 x 32) still fit in L2.
constexpr Index kKeptKc = 4 * kKc;

Index round_up(Index x, Index to) { return (x + to - 1) / to * to; }

/// Load/store masks of the two vectors of a kNr-wide row of which the first `cols` are real.
struct ColumnMasks {
  __mmask16 lo, hi;
  explicit ColumnMasks(Index cols)
      : lo(static_cast<__mmask16>(cols >= 16 ? 0xFFFF : (1u << cols) - 1)),
        hi(static_cast<__mmask16>(cols >= 32 ? 0xFFFF : cols <= 16 ? 0 : (1u << (cols - 16)) - 1)) {}
};

/// Per-thread packing buffers (64-byte aligned: the kernel's panel loads are aligned).
struct ThreadBuffers {
  AlignedBuffer<float> a, b;
};
ThreadBuffers& thread_buffers() {
  thread_local ThreadBuffers buffers;
  return buffers;
}

/// Transposes the 16 x 16 block held in rows[0..15] in place: rows[j] becomes column j.
/// (The usual three rounds: interleave pairs of rows, then pairs of pairs, then 128-bit lanes.)
inline void transpose_16x16(__m512 rows[16]) {
  __m512 t[16];
  for (int i = 0; i < 16; i += 2) {
    t[i] = _mm512_unpacklo_ps(rows[i], rows[i + 1]);
    t[i + 1] = _mm512_unpackhi_ps(rows[i], rows[i + 1]);
  }
  for (int i = 0; i < 16; i += 4) {
    rows[i] = _mm512_shuffle_ps(t[i], t[i + 2], _MM_SHUFFLE(1, 0, 1, 0));
    rows[i + 1] = _mm512_shuffle_ps(t[i], t[i + 2], _MM_SHUFFLE(3, 2, 3, 2));
    rows[i + 2] = _mm512_shuffle_ps(t[i + 1], t[i + 3], _MM_SHUFFLE(1, 0, 1, 0));
    rows[i + 3] = _mm512_shuffle_ps(t[i + 1], t[i + 3], _MM_SHUFFLE(3, 2, 3, 2));
  }
  for (int h = 0; h < 16; h += 8)
    for (int i = 0; i < 4; ++i) {
      t[h + i] = _mm512_shuffle_f32x4(rows[h + i], rows[h + i + 4], 0x88);
      t[h + i + 4] = _mm512_shuffle_f32x4(rows[h + i], rows[h + i + 4], 0xdd);
    }
  for (int i = 0; i < 8; ++i) {
    rows[i] = _mm512_shuffle_f32x4(t[i], t[i + 8], 0x88);
    rows[i + 8] = _mm512_shuffle_f32x4(t[i], t[i + 8], 0xdd);
  }
}

/// Writes the transpose of a `count` x `depth` strip (rows src, src + ld, ...) as `depth` rows
/// of `width` values (count <= width <= 16), the rows `stride` apart:
/// dst[p * stride + r] = src[r * ld + p] for r < count, and 0 for count <= r < width.
/// 16 x 16 blocks go through registers, the depth's remainder through scalars.
void transpose_strip(const float* src, Index ld, Index count, Index depth, float* dst, Index stride, Index width) {
  const __mmask16 lanes = static_cast<__mmask16>((1u << width) - 1);
  Index p = 0;
  for (; p + 16 <= depth; p += 16) {
    __m512 block[16];
    for (Index r = 0; r < 16; ++r) block[r] = r < count ? _mm512_loadu_ps(src + r * ld + p) : _mm512_setzero_ps();
    transpose_16x16(block);
    for (Index j = 0; j < 16; ++j) _mm512_mask_storeu_ps(dst + (p + j) * stride, lanes, block[j]);
  }
  for (; p < depth; ++p)
    for (Index r = 0; r < width; ++r) dst[p * stride + r] = r < count ? src[r * ld + p] : 0.0f;
}

/// op(A)[i0 : i0+mc, p0 : p0+kc] into kMr-row panels: panel r holds, for each depth step p, the
/// kMr values op(A)[i0 + r kMr + 0..kMr-1, p0 + p] (rows past mc are zero).
void pack_a(const GemmOperand& A, Index i0, Index mc, Index p0, Index kc, float* dst) {
  for (Index r0 = 0; r0 < mc; r0 += kMr, dst += kMr * kc) {
    const Index rows = std::min(kMr, mc - r0);
    if (A.transposed) {  // op(A)(i, p) = A[p][i]: each depth step is a contiguous run of rows
      for (Index p = 0; p < kc; ++p) {
        const float* src = A.data + (p0 + p) * A.stride + i0 + r0;
        float* out = dst + p * kMr;
        for (Index r = 0; r < rows; ++r) out[r] = src[r];
        for (Index r = rows; r < kMr; ++r) out[r] = 0.0f;
      }
    } else {  // op(A)(i, p) = A[i][p]: a transposition
      transpose_strip(A.data + (i0 + r0) * A.stride + p0, A.stride, rows, kc, dst, kMr, kMr);
    }
  }
}

/// op(B)[p0 : p0+kc, j0 : j0+nc] into kNr-column panels: panel q holds, for each depth step p,
/// the kNr values op(B)[p0 + p, j0 + q kNr + 0..kNr-1] (columns past nc are zero).
void pack_b(const GemmOperand& B, Index p0, Index kc, Index j0, Index nc, float* dst) {
  for (Index q0 = 0; q0 < nc; q0 += kNr, dst += kNr * kc) {
    const Index cols = std::min(kNr, nc - q0);
    if (!B.transposed) {  // op(B)(p, j) = B[p][j]: each depth step is a contiguous run
      const ColumnMasks mask(cols);
      for (Index p = 0; p < kc; ++p) {
        const float* src = B.data + (p0 + p) * B.stride + j0 + q0;
        _mm512_store_ps(dst + p * kNr, _mm512_maskz_loadu_ps(mask.lo, src));
        _mm512_store_ps(dst + p * kNr + 16, _mm512_maskz_loadu_ps(mask.hi, src + 16));
      }
    } else {  // op(B)(p, j) = B[j][p]: a transposition, in two halves of 16 columns
      const float* src = B.data + (j0 + q0) * B.stride + p0;
      transpose_strip(src, B.stride, std::min<Index>(16, cols), kc, dst, kNr, 16);
      transpose_strip(src + 16 * B.stride, B.stride, std::max<Index>(0, cols - 16), kc, dst + 16, kNr, 16);
    }
  }
}

/// C tile (Rows x up to kNr, row stride ldc) = alpha * a_panel . b_panel + (overwrite ? 0 : C).
template <int Rows>
void micro_kernel(Index kc, const float* __restrict a, const float* __restrict b, float* c, Index ldc, __mmask16 lo,
                  __mmask16 hi, float alpha, bool overwrite) {
  __m512 acc0[Rows], acc1[Rows];
#pragma GCC unroll 12
  for (int r = 0; r < Rows; ++r) {
    acc0[r] = acc1[r] = _mm512_setzero_ps();
    // C's tile is read (or its lines claimed) only after the loop: start fetching it now.
    _mm_prefetch(reinterpret_cast<const char*>(c + r * ldc), _MM_HINT_T0);
    _mm_prefetch(reinterpret_cast<const char*>(c + r * ldc + 16), _MM_HINT_T0);
  }
  for (Index p = 0; p < kc; ++p, a += kMr, b += kNr) {
    const __m512 b0 = _mm512_load_ps(b), b1 = _mm512_load_ps(b + 16);
#pragma GCC unroll 12
    for (int r = 0; r < Rows; ++r) {
      const __m512 ar = _mm512_set1_ps(a[r]);
      acc0[r] = _mm512_fmadd_ps(ar, b0, acc0[r]);
      acc1[r] = _mm512_fmadd_ps(ar, b1, acc1[r]);
    }
  }
  const __m512 scale = _mm512_set1_ps(alpha);
#pragma GCC unroll 12
  for (int r = 0; r < Rows; ++r) {
    float* row = c + r * ldc;
    if (overwrite) {
      _mm512_mask_storeu_ps(row, lo, _mm512_mul_ps(scale, acc0[r]));
      _mm512_mask_storeu_ps(row + 16, hi, _mm512_mul_ps(scale, acc1[r]));
    } else {
      _mm512_mask_storeu_ps(row, lo, _mm512_fmadd_ps(scale, acc0[r], _mm512_maskz_loadu_ps(lo, row)));
      _mm512_mask_storeu_ps(row + 16, hi, _mm512_fmadd_ps(scale, acc1[r], _mm512_maskz_loadu_ps(hi, row + 16)));
    }
  }
}

using MicroKernel = void (*)(Index, const float*, const float*, float*, Index, __mmask16, __mmask16, float, bool);
template <int... R>
constexpr auto kernel_table(std::integer_sequence<int, R...>) {
  return std::array<MicroKernel, sizeof...(R)>{&micro_kernel<R + 1>...};
}
/// kMicroKernels[rows - 1]: the kernel for a tile of `rows` rows (the last panel of a block may be short).
constexpr auto kMicroKernels = kernel_table(std::make_integer_sequence<int, kMr>{});

/// C[m0:m1, n0:n1] (+)= alpha op(A) op(B) on the calling thread. `packed_b`, when given, is op(B)
/// already in panels (a kept copy, see KeptPanels: each panel holds the whole depth); otherwise B
/// is packed here block by block (each panel holds one depth block).
void share(const GemmOperand& A, const GemmOperand& B, const KeptPanels* packed_b, Index m0, Index m1, Index n0, Index n1, float* c,
           Index ldc, bool accumulate, float alpha) {
  const Index k = A.op_cols();
  if (m0 >= m1 || n0 >= n1) return;
  ThreadBuffers& buffers = thread_buffers();
  const Index nc = n1 - n0, mc_max = std::min(kMc, round_up(m1 - m0, kMr));
  const Index depth_block = packed_b ? kKeptKc : kKc;
  float* a_block = buffers.a.grow(static_cast<std::size_t>(mc_max * depth_block));
  float* b_own = packed_b ? nullptr : buffers.b.grow(static_cast<std::size_t>(round_up(nc, kNr) * kKc));
  for (Index p0 = 0; p0 < k; p0 += depth_block) {
    const Index kc = std::min(depth_block, k - p0);
    const float* b_block = packed_b ? packed_b->panels(p0, n0) : b_own;
    const Index panel_depth = packed_b ? k : kc;  // floats between consecutive panels, per column
    if (!packed_b) pack_b(B, p0, kc, n0, nc, b_own);
    const bool overwrite = p0 == 0 && !accumulate;
    for (Index i0 = m0; i0 < m1; i0 += kMc) {
      const Index mc = std::min(kMc, m1 - i0);
      pack_a(A, i0, mc, p0, kc, a_block);
      for (Index q0 = 0; q0 < nc; q0 += kNr) {
        const ColumnMasks mask(std::min(kNr, nc - q0));
        const float* b_panel = b_block + q0 * panel_depth;
        for (Index r0 = 0; r0 < mc; r0 += kMr) {
          const Index rows = std::min(kMr, mc - r0);
          kMicroKernels[static_cast<std::size_t>(rows - 1)](kc, a_block + r0 * kc, b_panel, c + (i0 + r0) * ldc + n0 + q0, ldc,
                                                           mask.lo, mask.hi, alpha, overwrite);
        }
      }
    }
  }
}

}  // namespace

void KeptPanels::pack(const GemmOperand& B, bool parallel) {
  k_ = B.op_rows();
  n_ = B.op_cols();
  const Index padded = round_up(n_, kNr);
  float* data = storage_.fit(static_cast<std::size_t>(padded * k_));
  parallel_for(padded / kNr, parallel, [&](Index q) { pack_b(B, 0, k_, q * kNr, std::min(kNr, n_ - q * kNr), data + q * kNr * k_); });
}

const float* KeptPanels::panels(Index p0, Index j0) const { return storage_.data() + j0 * k_ + p0 * kNr; }

void avx512_gemm(const GemmOperand& A, const GemmOperand& B, const KeptPanels* packed_b, float* c, Index ldc, bool accumulate, float alpha,
                 int threads) {
  const Index m = A.op_rows(), n = B.op_cols();
  if (A.op_cols() == 0) {  // an empty sum: the blocked loop below would not touch C
    if (!accumulate)
      for (Index i = 0; i < m; ++i) std::fill(c + i * ldc, c + i * ldc + n, 0.0f);
    return;
  }
  if (threads <= 1) {
    share(A, B, packed_b, 0, m, 0, n, c, ldc, accumulate, alpha);
    return;
  }
  // One contiguous share of the larger output dimension per thread, in whole tiles; each thread
  // packs what it reads, so the threads never wait for each other.
  const bool split_n = n >= m;
  const Index unit = split_n ? kNr : kMr, units = ((split_n ? n : m) + unit - 1) / unit;
  const int parts = static_cast<int>(std::min<Index>(threads, units));
  if (parts <= 1) {  // no one-thread team: libgomp allocates one per region (autograd/parallel.hpp)
    share(A, B, packed_b, 0, m, 0, n, c, ldc, accumulate, alpha);
    return;
  }
#pragma omp parallel num_threads(parts)
  {
    const Index t = omp_get_thread_num(), nt = omp_get_num_threads();
    const Index lo = std::min(units, units * t / nt) * unit, hi = std::min((split_n ? n : m), units * (t + 1) / nt * unit);
    if (split_n)
      share(A, B, packed_b, 0, m, lo, hi, c, ldc, accumulate, alpha);
    else
      share(A, B, packed_b, lo, hi, 0, n, c, ldc, accumulate, alpha);
  }
}

#endif  // SUHMO_HAVE_AVX512_GEMM

}  // namespace ad
SUHMO_END
