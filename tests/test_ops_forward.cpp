// Forward values of the ops against plain-Eigen references (OpInfo's `ref`).
#include "tests/gradcheck.hpp"

using namespace suhmo;
using namespace suhmo::ad;

namespace {
Mat val(Var v) { return v.val(); }
}  // namespace

TEST_CASE("op forward values match plain Eigen", "[ops]") {
  std::mt19937_64 rng(11);
  Mat A = test::randn(3, 4, rng), B = test::randn(4, 5, rng), C = test::randn(3, 4, rng);
  tape().clear();
  Var a = tape().constant(A), b = tape().constant(B), c = tape().constant(C);
  CHECK(val(matmul(a, b)).isApprox(A * B));
  CHECK(val(matmul_nt(a, c)).isApprox(A * C.transpose()));
  CHECK(val(matmul_tn(a, c)).isApprox(A.transpose() * C));
  CHECK(val(mul(a, c)).isApprox(Mat(A.cwiseProduct(C))));
  CHECK(val(sum_over_rows(a)).isApprox(Mat(A.colwise().sum())));
  CHECK(val(mean_over_cols(a)).isApprox(Mat(A.rowwise().mean())));
  CHECK(val(transpose(a)).isApprox(Mat(A.transpose())));
  Mat r = val(reshape(a, 2, 6));
  CHECK(r(1, 0) == A(1, 2));  // row-major order preserved
  Mat s = val(softmax_rows(a, true));
  CHECK(s(0, 1) == 0.0);
  CHECK(s(0, 0) == Approx(1.0));
  CHECK(s.row(2).sum() == Approx(1.0));
  Mat ln = val(layer_norm(a, tape().constant(Mat::Ones(1, 4)), tape().constant(Mat::Zero(1, 4))));
  CHECK(ln.row(0).mean() == Approx(0.0).margin(1e-12));
  CHECK((ln.row(0).array().square().mean()) == Approx(1.0).epsilon(1e-4));
  tape().clear();
}

TEST_CASE("pair ops follow the pair layout", "[ops]") {
  Mat X(4, 2);
  X << 1, 5, 3, 2, -1, 0, -2, 4;
  tape().clear();
  Var x = tape().constant(X);
  Mat pm = pair_max(x).val();
  Mat expect(4, 2);
  expect << 3, 5, 3, 5, -1, 4, -1, 4;
  CHECK(pm == expect);
  Mat pr = pair_reduce(x).val();
  CHECK(pr == expect(Eigen::seq(0, 3, 2), Eigen::all));
  Mat ps = pair_swap(x).val();
  CHECK(ps.row(0) == X.row(1));
  CHECK(ps.row(3) == X.row(2));
  tape().clear();
}

TEST_CASE("attention equals the composite of primitive ops", "[ops]") {
  std::mt19937_64 rng(5);
  const Index B = 2, T = 4, d = 3;
  Mat Q = test::randn(B * T, d, rng), K = test::randn(B * T, d, rng), V = test::randn(B * T, 2, rng);
  tape().clear();
  Mat fused = attention(tape().constant(Q), tape().constant(K), tape().constant(V), B, true).val();
  for (Index b = 0; b < B; ++b) {
    Var q = tape().constant(Q.middleRows(b * T, T)), k = tape().constant(K.middleRows(b * T, T));
    Var p = softmax_rows(scale(matmul_nt(q, k), 1.0 / std::sqrt(3.0)), true);
    Mat ref = matmul(p, tape().constant(V.middleRows(b * T, T))).val();
    CHECK(fused.middleRows(b * T, T).isApprox(ref, 1e-12));
  }
  tape().clear();
}
