// The engine's GEMM entry (autograd/gemm.hpp): every transposition against plain Eigen, on one and
// on two threads, and the packed-operand reuse of ConstantOperandScope.
#include <omp.h>

#include <random>

#include <catch2/catch.hpp>

#include "autograd/gemm.hpp"
#include "autograd/params.hpp"
#include "nn/optim.hpp"
#include "tests/gradcheck.hpp"

using namespace suhmo;
using namespace suhmo::ad;

namespace {

struct Shape {
  Index m, n, k;
};

// Small, odd, and large enough to split across threads (along n, and along m: 200x64) and into
// several depth and row blocks; 4800 rows is past the packed-reuse limit (the ordinary path).
const Shape kShapes[] = {{1, 1, 1}, {3, 5, 7}, {32, 512, 128}, {50, 301, 3001}, {200, 64, 300}, {4800, 96, 40}, {17, 1000, 600}};

/// op(X) as a plain matrix, and X stored so that op(X) = X^T when `transposed`.
Mat stored(const Mat& op_x, bool transposed) { return transposed ? Mat(op_x.transpose()) : op_x; }

/// C = op(A) op(B) through ad::gemm, with B's stored form given (so the same memory can be reused).
Mat product(const Mat& a_stored, bool ta, const Mat& b_stored, bool tb) {
  GemmOperand a = operand(a_stored, ta), b = operand(b_stored, tb);
  Mat c(a.op_rows(), b.op_cols());
  gemm(a, b, c, false);
  return c;
}

double rel_error(const Mat& got, const Mat& want) { return (got - want).norm() / std::max(1e-300, want.norm()); }

class Threads {
 public:
  explicit Threads(int n) : saved_(omp_get_max_threads()) { omp_set_num_threads(n); }
  ~Threads() { omp_set_num_threads(saved_); }

 private:
  int saved_;
};

}  // namespace

TEST_CASE("gemm equals Eigen's product for every transposition, on 1 and 2 threads", "[gemm]") {
  std::mt19937_64 rng(5);
  for (int threads : {1, 2}) {
    Threads t(threads);
    for (const Shape& s : kShapes)
      for (bool ta : {false, true})
        for (bool tb : {false, true}) {
          Mat A = test::randn(s.m, s.k, rng), B = test::randn(s.k, s.n, rng);
          Mat want = A * B;
          INFO("threads " << threads << " m " << s.m << " n " << s.n << " k " << s.k << " ta " << ta << " tb " << tb);
          CHECK(rel_error(product(stored(A, ta), ta, stored(B, tb), tb), want) < 1e-13);
          // Accumulating form with a scale: C = C0 + alpha op(A) op(B).
          Mat c = Mat::Ones(s.m, s.n);
          gemm(operand(stored(A, ta), ta), operand(stored(B, tb), tb), c, true, Real(-0.5));
          CHECK(rel_error(c, Mat(Mat::Ones(s.m, s.n) - 0.5 * want)) < 1e-13);
        }
  }
}

TEST_CASE("inside a ConstantOperandScope, reused right operands give the same products", "[gemm]") {
  std::mt19937_64 rng(6);
  for (int threads : {1, 2}) {
    Threads t(threads);
    for (const Shape& s : kShapes)
      for (bool ta : {false, true})
        for (bool tb : {false, true}) {
          Mat A = test::randn(s.m, s.k, rng), B = test::randn(s.k, s.n, rng), A2 = test::randn(s.m, s.k, rng);
          const Mat b = stored(B, tb);
          INFO("threads " << threads << " m " << s.m << " n " << s.n << " k " << s.k << " ta " << ta << " tb " << tb);
          ConstantOperandScope scope({std::span<const Real>(b.data(), static_cast<std::size_t>(b.size()))});
          // First use packs on the fly; the second packs into the kept copy; the third reads it.
          // Different left operands each time, so a stale or misplaced block would show.
          for (int use = 0; use < 3; ++use) {
            const Mat& a = use == 1 ? A2 : A;
            CHECK(rel_error(product(stored(a, ta), ta, b, tb), Mat(a * B)) < 1e-13);
          }
          // A product with a row-subset left operand (another m) still reads the same copy.
          const Index rows = std::max<Index>(1, s.m / 3);
          Mat top = A.topRows(rows);
          CHECK(rel_error(product(stored(top, ta), ta, b, tb), Mat(top * B)) < 1e-13);
        }
  }
}

TEST_CASE("a closed scope forgets its packed operands: new weights give new products", "[gemm]") {
  std::mt19937_64 rng(7);
  Mat A = test::randn(32, 256, rng), W = test::randn(512, 256, rng);  // x W^T, as nn::Linear
  const std::span<const Real> weights(W.data(), static_cast<std::size_t>(W.size()));
  for (int step = 0; step < 3; ++step) {
    {
      ConstantOperandScope scope({weights});
      for (int use = 0; use < 3; ++use) CHECK(rel_error(product(A, false, W, true), Mat(A * W.transpose())) < 1e-13);
      CHECK(declared_constant(W.data() + 7, 1));
    }
    CHECK_FALSE(declared_constant(W.data(), static_cast<std::size_t>(W.size())));
    W.array() += 1.0;  // the optimiser's update, outside the scope
  }
  // Memory outside every declared range is never reused, even inside a scope.
  Mat other = test::randn(512, 256, rng);
  ConstantOperandScope scope({weights});
  const std::size_t kept = packed_operand_count();
  for (int use = 0; use < 3; ++use) {
    CHECK(rel_error(product(A, false, other, true), Mat(A * other.transpose())) < 1e-13);
    other.array() *= 2.0;  // legal: `other` was not declared constant
  }
  CHECK(packed_operand_count() == kept);
}

TEST_CASE("packed copies are released once unused for several scopes", "[gemm]") {
  std::mt19937_64 rng(8);
  Mat A = test::randn(16, 64, rng), W = test::randn(128, 64, rng);
  const std::span<const Real> weights(W.data(), static_cast<std::size_t>(W.size()));
  {
    ConstantOperandScope scope({weights});
    product(A, false, W, true);
    product(A, false, W, true);
  }
  CHECK(packed_operand_count() >= 1);
  for (long i = 0; i < kPackedOperandLifetime - 1; ++i) ConstantOperandScope idle({});
  CHECK(packed_operand_count() >= 1);
  for (int i = 0; i < 2; ++i) ConstantOperandScope idle({});
  CHECK(packed_operand_count() == 0);
}

TEST_CASE("Adam refuses to step while a scope declares its parameters constant", "[gemm][optim]") {
  ParamStore store;
  store.add("w", 4, 4);
  nn::Adam adam(store);
  {
    ConstantOperandScope scope({store.value_span()});
    CHECK_THROWS_WITH(adam.step(), Catch::Contains("ConstantOperandScope"));
  }
  CHECK_NOTHROW(adam.step());
}
