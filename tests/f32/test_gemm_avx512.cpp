// The AVX-512 kernel of ad::gemm (autograd/gemm_avx512.hpp), float32 build: against float64
// products of the same float32 inputs, over every transposition, strided operands, scaling,
// accumulation, and sizes on both sides of each tile and block edge (rows 12, columns 32, depth
// 256 and the 16-wide transposes); kept panels under ConstantOperandScope; nested products; and
// no heap allocation once its buffers have grown.
#include <omp.h>

#include <random>

#include <catch2/catch.hpp>

#include "autograd/gemm.hpp"
#include "autograd/gemm_avx512.hpp"
#include "bench/alloc_counter.hpp"
#include "tests/f32/gemm_test_util.hpp"

using namespace suhmo;
using namespace suhmo::ad;

#if SUHMO_HAVE_AVX512_GEMM

namespace {

using test::kTolerance;
using test::Mat64;
using test::random_mat;
using test::rel_error;

/// op(A), op(B) of the given sizes, each stored with 3 spare columns (strides > cols).
struct Operands {
  Mat a_store, b_store;
  GemmOperand a, b;
  Mat64 want;  // op(A) op(B) in float64
  Operands(Index m, Index n, Index k, bool ta, bool tb, std::mt19937_64& rng) {
    const Index a_rows = ta ? k : m, a_cols = ta ? m : k, b_rows = tb ? n : k, b_cols = tb ? k : n;
    a_store = random_mat(a_rows, a_cols + 3, rng);
    b_store = random_mat(b_rows, b_cols + 3, rng);
    a = {a_store.data(), a_rows, a_cols, a_store.cols(), ta};
    b = {b_store.data(), b_rows, b_cols, b_store.cols(), tb};
    Mat64 a64 = a_store.leftCols(a_cols).cast<double>(), b64 = b_store.leftCols(b_cols).cast<double>();
    if (ta) a64.transposeInPlace();
    if (tb) b64.transposeInPlace();
    want = a64 * b64;
  }
};

}  // namespace

TEST_CASE("the AVX-512 kernel is the float32 build's default back end", "[gemm][avx512]") {
  CHECK(gemm_backend_available(GemmBackend::avx512));
  CHECK(gemm_backend() == GemmBackend::avx512);
  CHECK(parse_gemm_backend("avx512") == GemmBackend::avx512);
  CHECK_THROWS_AS(parse_gemm_backend("mkl"), std::invalid_argument);
}

TEST_CASE("AVX-512 products equal float64 products at every edge, transposition, stride, scale and accumulation",
          "[gemm][avx512]") {
  std::mt19937_64 rng(21);
  struct Shape {
    Index m, n, k;
  };
  // Sizes at and around the tile (12 x 32), the transposes (16), the row block (144) and the
  // depth blocks (256; 1024 with kept panels); 1 where a size can be 1, and an empty depth (C = 0).
  const Shape shapes[] = {{1, 1, 1},     {12, 32, 16},  {13, 33, 17},   {11, 31, 15},  {7, 16, 300},
                          {145, 65, 257}, {24, 100, 512}, {300, 47, 129}, {40, 257, 31}, {144, 64, 255}, {13, 40, 1100}, {5, 40, 0}};
  for (int threads : {1, 2})
    for (const Shape& s : shapes)
      for (bool ta : {false, true})
        for (bool tb : {false, true}) {
          Operands op(s.m, s.n, s.k, ta, tb, rng);
          INFO("threads " << threads << " m " << s.m << " n " << s.n << " k " << s.k << " ta " << ta << " tb " << tb);
          Mat c_store = Mat::Constant(s.m, s.n + 3, 7.0f);
          avx512_gemm(op.a, op.b, nullptr, c_store.data(), c_store.cols(), false, 1.0f, threads);
          CHECK(rel_error(c_store.leftCols(s.n), op.want) < kTolerance);
          CHECK((c_store.rightCols(3).array() == 7.0f).all());  // the padding is untouched

          // C = C0 + alpha op(A) op(B), C0 = 1, from B's kept panels.
          KeptPanels panels;
          panels.pack(op.b, threads > 1);
          Mat c = Mat::Ones(s.m, s.n);
          avx512_gemm(op.a, op.b, &panels, c.data(), c.cols(), true, -0.5f, threads);
          CHECK(rel_error(c, Mat64(Mat64::Ones(s.m, s.n) - 0.5 * op.want)) < kTolerance);
        }
}

TEST_CASE("ad::gemm sends large products to the AVX-512 kernel, nested ones too, and small ones to Eigen", "[gemm][avx512]") {
  std::mt19937_64 rng(22);
  Operands large(200, 300, 400, false, true, rng), small(8, 16, 8, false, false, rng);
  Mat c(200, 300), results[2] = {Mat(200, 300), Mat(200, 300)}, small_c(8, 16);
  gemm(large.a, large.b, c.data(), c.cols(), false);
  CHECK(rel_error(c, large.want) < kTolerance);
#pragma omp parallel num_threads(2)
  gemm(large.a, large.b, results[omp_get_thread_num()].data(), 300, false);
  for (const Mat& r : results) CHECK(rel_error(r, large.want) < kTolerance);
  gemm(small.a, small.b, small_c.data(), small_c.cols(), false);
  CHECK(rel_error(small_c, small.want) < kTolerance);
  // Eigen's kernel sums in another order: the two back ends agree to rounding, not bit for bit.
  GemmBackendScope eigen(GemmBackend::eigen);
  Mat on_eigen(200, 300);
  gemm(large.a, large.b, on_eigen.data(), on_eigen.cols(), false);
  CHECK(rel_error(on_eigen, large.want) < kTolerance);
  CHECK((on_eigen - c).cwiseAbs().maxCoeff() > 0.0f);
}

TEST_CASE("kept AVX-512 panels give the products of the current weights, scope after scope", "[gemm][avx512]") {
  std::mt19937_64 rng(23);
  Mat W = random_mat(520, 260, rng);
  // Kept in both orientations (x W^T and dY W).
  test::check_kept_weights_over_scopes(W, rng, packed_operand_bytes, 2 * sizeof(Real) * 520 * 260);
}

TEST_CASE("AVX-512 products allocate nothing once their buffers have grown", "[gemm][avx512][alloc]") {
  if (!alloc_counter::alloc_counting_available()) {
    WARN("allocation counting is not available in this build (sanitizer): skipped");
    return;
  }
  std::mt19937_64 rng(24);
  Mat x = random_mat(120, 1024, rng), w = random_mat(4096, 1024, rng), y(120, 4096), big = random_mat(1000, 1024, rng),
      big_y(1000, 4096), results[2] = {Mat(120, 4096), Mat(120, 4096)};
  const std::span<const Real> weights(w.data(), static_cast<std::size_t>(w.size()));
  auto products = [&] {
    ConstantOperandScope scope({weights});
    for (int use = 0; use < 3; ++use) gemm(operand(x), operand(w, true), y, true);  // thin: kept panels
    gemm(operand(big), operand(w, true), big_y, false);                              // many rows: packed per call
    gemm(operand(y), operand(w), x, false);                                          // the backward's dY W
#pragma omp parallel num_threads(2)
    gemm(operand(x), operand(w, true), results[omp_get_thread_num()], false);  // nested, per thread
  };
  products();  // grows the buffers and makes the kept panels
  const alloc_counter::AllocCounts before = alloc_counter::alloc_counts();
  products();
  const alloc_counter::AllocCounts d = alloc_counter::alloc_counts() - before;
  CHECK(d.blocks == 0);
  CHECK(d.bytes == 0);
}

#else

TEST_CASE("the AVX-512 kernel is absent from builds not compiled for AVX-512F", "[gemm][avx512]") {
  CHECK_FALSE(gemm_backend_available(GemmBackend::avx512));
  CHECK_THROWS_AS(set_gemm_backend(GemmBackend::avx512), std::invalid_argument);
}

#endif
