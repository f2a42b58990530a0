// The pair ops of SUHMo. A batch of B sequences (B even) holds B/2 pairs: rows 2k and 2k+1 are
// the two members of pair k, generated together and judged together.
#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace ad {

namespace {
void check_pairs(const char* op, const Var& x) {
  SUHMO_CHECK_SHAPE(x.rows() % 2 == 0, op, "needs an even number of rows (pairs of samples), got " + shape_str(x));
}
}  // namespace

/// Batch-pool: y_{2k,j} = y_{2k+1,j} = max(x_{2k,j}, x_{2k+1,j}).   (B,C) -> (B,C).
/// d x_{argmax} += dy_{2k,j} + dy_{2k+1,j}  (a tie goes to row 2k, as a subgradient).
Var pair_max(Var x) {
  check_pairs("pair_max", x);
  MatMap y = tape().new_value(x.rows(), x.cols());
  for (Index k = 0; k < x.rows() / 2; ++k) {
    y.row(2 * k) = x.val().row(2 * k).cwiseMax(x.val().row(2 * k + 1));
    y.row(2 * k + 1) = y.row(2 * k);
  }
  return make_op("pair_max", y, {x}, [x](const Node& n) {
    ConstMatMap xv(x.val().data(), x.rows(), x.cols());
    MatMap dx = x.grad();
    MatMap dy = n.gradient();
    for (Index k = 0; k < x.rows() / 2; ++k)
      for (Index j = 0; j < x.cols(); ++j) {
        Real g = dy(2 * k, j) + dy(2 * k + 1, j);
        dx(xv(2 * k, j) >= xv(2 * k + 1, j) ? 2 * k : 2 * k + 1, j) += g;
      }
  });
}
SUHMO_REGISTER_OP("pair_max");

/// y_{k,j} = max(x_{2k,j}, x_{2k+1,j}).   (B,C) -> (B/2,C).   d x_{argmax} += dy_{k,j}.
Var pair_reduce(Var x) {
  check_pairs("pair_reduce", x);
  MatMap y = tape().new_value(x.rows() / 2, x.cols());
  for (Index k = 0; k < x.rows() / 2; ++k) y.row(k) = x.val().row(2 * k).cwiseMax(x.val().row(2 * k + 1));
  return make_op("pair_reduce", y, {x}, [x](const Node& n) {
    ConstMatMap xv(x.val().data(), x.rows(), x.cols());
    MatMap dx = x.grad();
    MatMap dy = n.gradient();
    for (Index k = 0; k < x.rows() / 2; ++k)
      for (Index j = 0; j < x.cols(); ++j) dx(xv(2 * k, j) >= xv(2 * k + 1, j) ? 2 * k : 2 * k + 1, j) += dy(k, j);
  });
}
SUHMO_REGISTER_OP("pair_reduce");

/// y_{2k} = x_{2k+1}, y_{2k+1} = x_{2k}: each row sees its partner.   dx_{2k+1} += dy_{2k}, ...
/// For sequences stored batch-major (row b*T + t) use pair_swap on blocks via gather_rows.
Var pair_swap(Var x) {
  check_pairs("pair_swap", x);
  MatMap y = tape().new_value(x.rows(), x.cols());
  for (Index k = 0; k < x.rows() / 2; ++k) {
    y.row(2 * k) = x.val().row(2 * k + 1);
    y.row(2 * k + 1) = x.val().row(2 * k);
  }
  return make_op("pair_swap", y, {x}, [x](const Node& n) {
    for (Index k = 0; k < x.rows() / 2; ++k) {
      x.grad().row(2 * k) += n.gradient().row(2 * k + 1);
      x.grad().row(2 * k + 1) += n.gradient().row(2 * k);
    }
  });
}
SUHMO_REGISTER_OP("pair_swap");

}  // namespace ad
SUHMO_END
