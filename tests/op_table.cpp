// The gradient-check table (our OpInfo-lite): one row per registered op with its test inputs.
// "every registered op has a row" fails when an op file registers a name missing here, so adding
// an op means one function in autograd/ plus one row below.
#include <algorithm>
#include <set>

#include "nn/linear.hpp"
#include "nn/lstm.hpp"
#include "tests/gradcheck.hpp"

using namespace suhmo;
using namespace suhmo::ad;
using suhmo::test::randn;
using suhmo::test::uniform;

namespace {

/// Input domains keep inputs away from kinks and outside their domain (flashlight's Clamp rule):
/// the finite difference must not straddle a point where the derivative jumps.
enum class Domain { Any, Positive, AwayFromZero, AwayFromPlusMinusOne, DistinctPairs };

Mat sample(Index r, Index c, Domain d, std::mt19937_64& rng) {
  switch (d) {
    case Domain::Any: return randn(r, c, rng);
    case Domain::Positive: return uniform(r, c, rng, 0.5, 2.0);
    case Domain::AwayFromZero:
    case Domain::AwayFromPlusMinusOne: {
      // |x| in [0.1, 1] for relu kinks at 0; shifted to +-[1.1, 2] or [-0.9, 0.9] around +-1.
      Mat m = uniform(r, c, rng, 0.1, 1.0);
      std::bernoulli_distribution sign(0.5);
      for (Index i = 0; i < m.size(); ++i) {
        double v = sign(rng) ? m.data()[i] : -m.data()[i];
        if (d == Domain::AwayFromPlusMinusOne) v = v > 0 ? 1.0 + v : v * 0.9;  // never within 0.1 of +-1
        m.data()[i] = d == Domain::AwayFromPlusMinusOne && sign(rng) ? -v : v;
      }
      return m;
    }
    case Domain::DistinctPairs: {
      // Pair members differ by at least 0.1 in every column, so the max never flips under eps.
      Mat m = randn(r, c, rng);
      for (Index k = 0; k + 1 < r; k += 2)
        for (Index j = 0; j < c; ++j)
          if (std::abs(m(k, j) - m(k + 1, j)) < 0.1) m(k + 1, j) = m(k, j) + (m(k + 1, j) >= m(k, j) ? 0.1 : -0.1);
      return m;
    }
  }
  return {};
}

struct OpRow {
  const char* name;
  std::vector<std::pair<Index, Index>> shapes;
  std::vector<Domain> domains;  // one per input (missing = Any)
  test::GradFn fn;
};

const Index kGatherIndex[] = {2, 0, 2, 1, 3};
// Fixed power-iteration vectors for the spectral_normalize row (u (1,3), v (1,4)).
const Real kSpectralU[] = {0.6, -0.48, 0.64};
const Real kSpectralV[] = {0.5, 0.5, -0.5, 0.5};

const std::vector<OpRow>& op_table() {
  static const std::vector<OpRow> rows = {
      {"matmul", {{3, 4}, {4, 5}}, {}, [](auto& x) { return matmul(x[0], x[1]); }},
      {"matmul_nt", {{3, 4}, {5, 4}}, {}, [](auto& x) { return matmul_nt(x[0], x[1]); }},
      {"matmul_tn", {{4, 3}, {4, 5}}, {}, [](auto& x) { return matmul_tn(x[0], x[1]); }},
      {"linear", {{3, 4}, {5, 4}, {1, 5}}, {}, [](auto& x) { return linear(x[0], x[1], x[2]); }},
      {"linear_leaky_relu", {{3, 4}, {5, 4}, {1, 5}}, {}, [](auto& x) { return linear_leaky_relu(x[0], x[1], x[2], 0.2); }},
      {"add", {{3, 4}, {3, 4}}, {}, [](auto& x) { return add(x[0], x[1]); }},
      {"sub", {{3, 4}, {3, 4}}, {}, [](auto& x) { return sub(x[0], x[1]); }},
      {"mul", {{3, 4}, {3, 4}}, {}, [](auto& x) { return mul(x[0], x[1]); }},
      {"scale", {{3, 4}}, {}, [](auto& x) { return scale(x[0], -1.7); }},
      {"add_scalar", {{3, 4}}, {}, [](auto& x) { return add_scalar(x[0], 0.3); }},
      {"add_rowvec", {{3, 4}, {1, 4}}, {}, [](auto& x) { return add_rowvec(x[0], x[1]); }},
      {"mul_rowvec", {{3, 4}, {1, 4}}, {}, [](auto& x) { return mul_rowvec(x[0], x[1]); }},
      {"sigmoid", {{3, 4}}, {}, [](auto& x) { return sigmoid(x[0]); }},
      {"tanh", {{3, 4}}, {}, [](auto& x) { return tanh(x[0]); }},
      {"relu", {{3, 4}}, {Domain::AwayFromZero}, [](auto& x) { return relu(x[0]); }},
      {"leaky_relu", {{3, 4}}, {Domain::AwayFromZero}, [](auto& x) { return leaky_relu(x[0], 0.01); }},
      {"exp", {{3, 4}}, {}, [](auto& x) { return exp(x[0]); }},
      {"log", {{3, 4}}, {Domain::Positive}, [](auto& x) { return log(x[0]); }},
      {"square", {{3, 4}}, {}, [](auto& x) { return square(x[0]); }},
      {"sum_all", {{3, 4}}, {}, [](auto& x) { return sum_all(x[0]); }},
      {"mean_all", {{3, 4}}, {}, [](auto& x) { return mean_all(x[0]); }},
      {"sum_over_rows", {{3, 4}}, {}, [](auto& x) { return sum_over_rows(x[0]); }},
      {"mean_over_rows", {{3, 4}}, {}, [](auto& x) { return mean_over_rows(x[0]); }},
      {"batch_mean_over_rows", {{3, 4}}, {}, [](auto& x) { return batch_mean_over_rows(x[0], {}); }},
      {"sum_over_cols", {{3, 4}}, {}, [](auto& x) { return sum_over_cols(x[0]); }},
      {"mean_over_cols", {{3, 4}}, {}, [](auto& x) { return mean_over_cols(x[0]); }},
      {"concat_cols", {{3, 2}, {3, 4}, {3, 1}}, {}, [](auto& x) { return concat_cols({x[0], x[1], x[2]}); }},
      {"concat_rows", {{2, 3}, {4, 3}}, {}, [](auto& x) { return concat_rows({x[0], x[1]}); }},
      {"slice_rows", {{5, 3}}, {}, [](auto& x) { return slice_rows(x[0], 1, 3); }},
      {"slice_cols", {{3, 5}}, {}, [](auto& x) { return slice_cols(x[0], 2, 2); }},
      {"gather_rows", {{4, 3}}, {}, [](auto& x) { return gather_rows(x[0], kGatherIndex, 5); }},
      {"transpose", {{3, 4}}, {}, [](auto& x) { return transpose(x[0]); }},
      {"reshape", {{3, 4}}, {}, [](auto& x) { return reshape(x[0], 2, 6); }},
      {"pair_max", {{4, 3}}, {Domain::DistinctPairs}, [](auto& x) { return pair_max(x[0]); }},
      {"pair_reduce", {{4, 3}}, {Domain::DistinctPairs}, [](auto& x) { return pair_reduce(x[0]); }},
      {"pair_swap", {{4, 3}}, {}, [](auto& x) { return pair_swap(x[0]); }},
      {"softmax_rows", {{3, 4}}, {}, [](auto& x) { return softmax_rows(x[0]); }},
      {"softmax_rows (causal)", {{4, 4}}, {}, [](auto& x) { return softmax_rows(x[0], true); }},
      {"layer_norm", {{3, 5}, {1, 5}, {1, 5}}, {}, [](auto& x) { return layer_norm(x[0], x[1], x[2]); }},
      {"attention", {{6, 3}, {6, 3}, {6, 2}}, {}, [](auto& x) { return attention(x[0], x[1], x[2], 2, false); }},
      {"attention (causal)", {{6, 3}, {6, 3}, {6, 2}}, {}, [](auto& x) { return attention(x[0], x[1], x[2], 2, true); }},
      {"attention (causal, cached keys)", {{2, 3}, {6, 3}, {6, 2}}, {}, [](auto& x) { return attention(x[0], x[1], x[2], 2, true); }},
      {"hinge_real", {{5, 1}}, {Domain::AwayFromPlusMinusOne}, [](auto& x) { return hinge_real(x[0]); }},
      {"hinge_fake", {{5, 1}}, {Domain::AwayFromPlusMinusOne}, [](auto& x) { return hinge_fake(x[0]); }},
      {"mse", {{3, 4}, {3, 4}}, {}, [](auto& x) { return mse(x[0], x[1]); }},
      {"gaussian_sample", {{3, 4}, {3, 4}, {3, 4}}, {}, [](auto& x) { return gaussian_sample(x[0], x[1], x[2]); }},
      {"kl_standard_normal", {{3, 4}, {3, 4}}, {}, [](auto& x) { return kl_standard_normal(x[0], x[1]); }},
      {"kl_diag_gaussians", {{3, 4}, {3, 4}, {3, 4}, {3, 4}}, {},
       [](auto& x) { return kl_diag_gaussians(x[0], x[1], x[2], x[3]); }},
      {"similarity_transform", {{3, 6}, {3, 4}}, {}, [](auto& x) { return similarity_transform(x[0], x[1]); }},
      // nn/ ops
      {"lstm_cell", {{2, 12}, {2, 6}, {12, 3}}, {}, [](auto& x) { return nn::lstm_cell(x[0], x[1], x[2]); }},
      {"lstm_step", {{2, 4}, {12, 4}, {1, 12}, {2, 6}, {12, 3}}, {},
       [](auto& x) { return nn::lstm_step(x[0], x[1], x[2], x[3], x[4]); }},
      {"lstm_sequence", {{6, 2}, {12, 2}, {1, 12}, {2, 6}, {12, 3}}, {},
       [](auto& x) { return nn::lstm_sequence(x[0], x[1], x[2], x[3], x[4], 3); }},
      {"spectral_normalize", {{3, 4}}, {}, [](auto& x) { return nn::spectral_normalize(x[0], kSpectralU, kSpectralV); }},
  };
  return rows;
}

/// The registered name a table row covers ("softmax_rows (causal)" covers "softmax_rows").
std::string base_name(const std::string& row) { return row.substr(0, row.find(" (")); }

std::vector<Mat> inputs_for(const OpRow& row, std::mt19937_64& rng) {
  std::vector<Mat> in;
  for (std::size_t i = 0; i < row.shapes.size(); ++i) {
    Domain d = i < row.domains.size() ? row.domains[i] : Domain::Any;
    in.push_back(sample(row.shapes[i].first, row.shapes[i].second, d, rng));
  }
  return in;
}

}  // namespace

TEST_CASE("every op passes the gradient check", "[gradcheck][ops]") {
  std::mt19937_64 rng(7);
  for (const OpRow& row : op_table()) {
    DYNAMIC_SECTION(row.name) {
      std::vector<Mat> in = inputs_for(row, rng);
      // The op under test must be the one that produced the output node.
      tape().clear();
      std::vector<Var> xs;
      for (const Mat& m : in) xs.push_back(tape().variable(m));
      REQUIRE(std::string(row.fn(xs).op()) == base_name(row.name));
      tape().clear();
      REQUIRE_GRADCHECK(row.name, row.fn, in);
    }
  }
}

TEST_CASE("every registered op has a row in the gradient-check table", "[gradcheck][ops]") {
  std::set<std::string> covered;
  for (const OpRow& row : op_table()) covered.insert(base_name(row.name));
  std::vector<std::string> missing;
  for (const RegisteredOp& op : registered_ops())
    if (!covered.count(op.name)) missing.push_back(std::string(op.name) + " (" + op.file + ")");
  INFO("ops without a gradcheck row: " << Catch::rangeToString(missing));
  REQUIRE(missing.empty());
  // And the other way round: every row names a registered op, which also proves the registrars
  // ran (a static archive could have let the linker drop them).
  std::set<std::string> registered;
  for (const RegisteredOp& op : registered_ops()) registered.insert(op.name);
  for (const std::string& name : covered) CHECK(registered.count(name) == 1);
}

TEST_CASE("the gradient check catches a wrong backward formula", "[gradcheck]") {
  // tanh with the derivative 1 - y (instead of 1 - y^2): a deliberate bug.
  auto wrong_tanh = [](const std::vector<Var>& x) {
    MatMap y = tape().new_value(x[0].rows(), x[0].cols());
    y.array() = x[0].val().array().tanh();
    Var in = x[0];
    return make_op("tanh", y, {in}, [in](const Node& n) {
      in.grad().array() += n.gradient().array() * (1.0 - n.value().array());
    });
  };
  std::mt19937_64 rng(3);
  auto report = test::gradcheck("wrong_tanh", wrong_tanh, {randn(3, 4, rng)});
  REQUIRE_FALSE(report.ok);
  REQUIRE_THAT(report.message, Catch::Contains("gradient mismatch") && Catch::Contains("input 0"));

  // A backward that assigns instead of accumulating.
  auto assigning_square = [](const std::vector<Var>& x) {
    MatMap y = tape().new_value(x[0].rows(), x[0].cols());
    y.array() = x[0].val().array().square();
    Var in = x[0];
    return make_op("square", y, {in}, [in](const Node& n) {
      in.grad().array() = 2.0 * in.val().array() * n.gradient().array();
    });
  };
  report = test::gradcheck("assigning_square", assigning_square, {randn(3, 4, rng)});
  REQUIRE_FALSE(report.ok);
  REQUIRE_THAT(report.message, Catch::Contains("accumulate"));
}

TEST_CASE("ops reject mismatched shapes naming the op and both shapes", "[ops]") {
  tape().clear();
  Var a = tape().variable(Mat::Zero(2, 3));
  Var b = tape().variable(Mat::Zero(3, 2));
  REQUIRE_THROWS_WITH(add(a, b), Catch::Contains("add") && Catch::Contains("(2x3)") && Catch::Contains("(3x2)"));
  REQUIRE_THROWS_WITH(matmul(a, a), Catch::Contains("matmul") && Catch::Contains("(2x3)"));
  REQUIRE_THROWS_WITH(add_rowvec(a, b), Catch::Contains("add_rowvec"));
  REQUIRE_THROWS_WITH(pair_max(tape().variable(Mat::Zero(3, 2))), Catch::Contains("even"));
  REQUIRE_THROWS_AS(slice_rows(a, 1, 5), ShapeError);
  tape().clear();
}
