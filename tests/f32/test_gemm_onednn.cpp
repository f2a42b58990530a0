// The oneDNN back end of ad::gemm (autograd/gemm_onednn.hpp), float32 build, chosen explicitly
// (the default is the AVX-512 kernel where the build has it): every transposition, strided
// operands, accumulation and scaling against a float64 product of the same float32 inputs; kept
// weights under ConstantOperandScope; the switch back to Eigen; and the products that must stay
// on Eigen (small, or inside a parallel region).
#include <omp.h>

#include <optional>
#include <random>

#include <catch2/catch.hpp>

#include "autograd/gemm.hpp"
#include "autograd/gemm_onednn.hpp"
#include "bench/alloc_counter.hpp"
#include "tests/f32/gemm_test_util.hpp"

using namespace suhmo;
using namespace suhmo::ad;

using test::kTolerance;
using test::Mat64;
using test::random_mat;
using test::rel_error;

TEST_CASE("oneDNN is in the float32 build; the default back end is the AVX-512 kernel where the build has it, else oneDNN",
          "[gemm][onednn]") {
  REQUIRE(onednn_available());
  CHECK(gemm_backend_available(GemmBackend::onednn));
  CHECK(gemm_backend() == (gemm_backend_available(GemmBackend::avx512) ? GemmBackend::avx512 : GemmBackend::onednn));
}

TEST_CASE("oneDNN products equal float64 products for every transposition, stride, scale and accumulation",
          "[gemm][onednn]") {
  GemmBackendScope onednn(GemmBackend::onednn);
  std::mt19937_64 rng(11);
  const int saved_threads = omp_get_max_threads();
  struct Shape {
    Index m, n, k;
  };
  // All above the size at which products go to oneDNN; odd sizes, a thin one, a deep one.
  const Shape shapes[] = {{120, 512, 300}, {33, 257, 129}, {300, 64, 1000}, {16, 1024, 64}};
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    for (const Shape& s : shapes)
      for (bool ta : {false, true})
        for (bool tb : {false, true}) {
          // Stored with 3 spare columns, so every operand and the result have a stride > cols.
          const Index a_rows = ta ? s.k : s.m, a_cols = ta ? s.m : s.k, b_rows = tb ? s.n : s.k, b_cols = tb ? s.k : s.n;
          Mat a_store = random_mat(a_rows, a_cols + 3, rng), b_store = random_mat(b_rows, b_cols + 3, rng);
          GemmOperand a{a_store.data(), a_rows, a_cols, a_store.cols(), ta};
          GemmOperand b{b_store.data(), b_rows, b_cols, b_store.cols(), tb};
          Mat64 a64 = a_store.leftCols(a_cols).cast<double>(), b64 = b_store.leftCols(b_cols).cast<double>();
          if (ta) a64.transposeInPlace();
          if (tb) b64.transposeInPlace();
          const Mat64 want = a64 * b64;
          INFO("threads " << threads << " m " << s.m << " n " << s.n << " k " << s.k << " ta " << ta << " tb " << tb);

          Mat c_store = Mat::Constant(s.m, s.n + 3, 7.0f);
          const std::size_t before = onednn_primitive_count();
          gemm(a, b, c_store.data(), c_store.cols(), false);
          CHECK(onednn_primitive_count() == before + 1);  // oneDNN ran it, not Eigen
          CHECK(rel_error(c_store.leftCols(s.n), want) < kTolerance);
          CHECK((c_store.rightCols(3).array() == 7.0f).all());  // the padding is untouched

          // C = C0 + alpha op(A) op(B), C0 = 1.
          Mat c = Mat::Ones(s.m, s.n);
          gemm(a, b, c.data(), c.cols(), true, -0.5f);
          CHECK(rel_error(c, Mat64(Mat64::Ones(s.m, s.n) - 0.5 * want)) < kTolerance);
          // The first case again reuses its primitive.
          const std::size_t cached = onednn_primitive_count();
          c_store.setZero();
          gemm(a, b, c_store.data(), c_store.cols(), false);
          CHECK(onednn_primitive_count() == cached);
          CHECK(rel_error(c_store.leftCols(s.n), want) < kTolerance);
        }
  }
  omp_set_num_threads(saved_threads);
}

TEST_CASE("kept oneDNN weights give the products of the current weights, scope after scope", "[gemm][onednn]") {
  GemmBackendScope onednn(GemmBackend::onednn);
  std::mt19937_64 rng(12);
  Mat W = random_mat(512, 256, rng);
  test::check_kept_weights_over_scopes(W, rng, onednn_packed_weight_bytes, 1);
  const std::span<const Real> weights(W.data(), static_cast<std::size_t>(W.size()));
  // Thin products only: a product with many rows re-lays out its own B.
  const std::size_t kept = onednn_packed_weight_bytes();
  ConstantOperandScope scope({weights});
  Mat x = random_mat(kThinProductRows + 1, 256, rng), y(kThinProductRows + 1, 512);
  for (int use = 0; use < 3; ++use) gemm(operand(x), operand(W, true), y, false);
  CHECK(onednn_packed_weight_bytes() == kept);
  CHECK(rel_error(y, Mat64(x.cast<double>() * W.cast<double>().transpose())) < kTolerance);
}

TEST_CASE("kept oneDNN weights are released once unused for several scopes", "[gemm][onednn]") {
  GemmBackendScope onednn(GemmBackend::onednn);
  std::mt19937_64 rng(13);
  Mat W = random_mat(1024, 128, rng), x = random_mat(64, 128, rng), y(64, 1024);
  const std::span<const Real> weights(W.data(), static_cast<std::size_t>(W.size()));
  {
    ConstantOperandScope scope({weights});
    gemm(operand(x), operand(W, true), y, false);
    gemm(operand(x), operand(W, true), y, false);
  }
  REQUIRE(onednn_packed_weight_bytes() >= 1024 * 128 * sizeof(Real));
  // Unused copies go when a later scope runs a oneDNN product, kPackedOperandLifetime scopes on.
  for (long i = 0; i < kPackedOperandLifetime; ++i) ConstantOperandScope idle({});
  Mat other = random_mat(64, 128, rng);
  ConstantOperandScope scope({});
  gemm(operand(x), operand(other, true), Mat(64, 64), false);
  CHECK(onednn_packed_weight_bytes() == 0);  // every copy, this test's and earlier ones, is unused that long
}

TEST_CASE("with the Eigen back end chosen, and for small or nested products, oneDNN is not used", "[gemm][onednn]") {
  GemmBackendScope onednn(GemmBackend::onednn);
  std::mt19937_64 rng(14);
  Mat a = random_mat(200, 300, rng), b = random_mat(300, 400, rng), c(200, 400);
  const Mat64 want = a.cast<double>() * b.cast<double>();
  {
    GemmBackendScope eigen(GemmBackend::eigen);
    const std::size_t before = onednn_primitive_count();
    gemm(operand(a), operand(b), c, false);
    CHECK(onednn_primitive_count() == before);
    CHECK(rel_error(c, want) < kTolerance);
  }
  // Below kLargeProductFlops.
  Mat small_a = random_mat(8, 16, rng), small_b = random_mat(16, 8, rng), small_c(8, 8);
  const std::size_t before = onednn_primitive_count();
  gemm(operand(small_a), operand(small_b), small_c, false);
  CHECK(onednn_primitive_count() == before);
  CHECK(rel_error(small_c, Mat64(small_a.cast<double>() * small_b.cast<double>())) < kTolerance);
  // Inside a parallel region every thread runs its own product on Eigen (oneDNN would run serially
  // there anyway, and its per-thread caches would fill every worker).
  Mat results[2] = {Mat(200, 400), Mat(200, 400)};
#pragma omp parallel num_threads(2)
  gemm(operand(a), operand(b), results[omp_get_thread_num()], false);
  for (const Mat& r : results) CHECK(rel_error(r, want) < kTolerance);
  CHECK(onednn_primitive_count() == before);
}

TEST_CASE("asking for oneDNN works in this build; the choice is reported back", "[gemm][onednn]") {
  GemmBackendScope eigen(GemmBackend::eigen);
  CHECK(gemm_backend() == GemmBackend::eigen);
  set_gemm_backend(GemmBackend::onednn);
  CHECK(gemm_backend() == GemmBackend::onednn);
}

// What oneDNN allocates per product once its primitive exists: a handful of small blocks (its
// argument map, measured 6 blocks of 32-104 bytes), never a workspace: that is ours.
constexpr std::uint64_t kOnednnBlocksPerProduct = 8, kOnednnBytesPerProduct = 1024;

TEST_CASE("a cached oneDNN product allocates only a few small blocks", "[gemm][onednn][alloc]") {
  GemmBackendScope onednn(GemmBackend::onednn);
  if (!alloc_counter::alloc_counting_available()) {
    WARN("allocation counting is not available in this build (sanitizer): skipped");
    return;
  }
  std::mt19937_64 rng(15);
  Mat a = random_mat(120, 1024, rng), w = random_mat(4096, 1024, rng), c(120, 4096);
  const std::span<const Real> weights(w.data(), static_cast<std::size_t>(w.size()));
  for (bool kept : {false, true}) {
    INFO((kept ? "with" : "without") << " a kept weight");
    auto product = [&] {
      std::optional<ConstantOperandScope> scope;
      if (kept) scope.emplace(std::initializer_list<std::span<const Real>>{weights});
      for (int use = 0; use < 4; ++use) gemm(operand(a), operand(w, true), c, true);
    };
    product();  // creates the primitives, the kept copy and the scratchpad
    const alloc_counter::AllocCounts before = alloc_counter::alloc_counts();
    product();
    const alloc_counter::AllocCounts d = alloc_counter::alloc_counts() - before;
    CHECK(d.blocks <= 4 * kOnednnBlocksPerProduct + (kept ? kOnednnBlocksPerProduct : 0));  // + the re-layout
    CHECK(d.bytes <= 5 * kOnednnBytesPerProduct);
  }
}
