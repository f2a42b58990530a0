// Reductions. Each backward spreads the output gradient back over the reduced axis.
#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace ad {

/// y = sum_ij x_ij.   (R,C) -> (1,1).   dx += dy.
Var sum_all(Var x) {
  MatMap y = tape().new_value(1, 1);
  y(0, 0) = x.val().sum();
  return make_op("sum_all", y, {x}, [x](const Node& n) { x.grad().array() += n.gradient()(0, 0); });
}
SUHMO_REGISTER_OP("sum_all");

/// y = mean_ij x_ij.   (R,C) -> (1,1).   dx += dy / (R C).
Var mean_all(Var x) {
  MatMap y = tape().new_value(1, 1);
  y(0, 0) = x.val().mean();
  return make_op("mean_all", y, {x}, [x](const Node& n) {
    x.grad().array() += n.gradient()(0, 0) / static_cast<Real>(x.size());
  });
}
SUHMO_REGISTER_OP("mean_all");

/// y_j = sum_i x_ij (column sums).   (R,C) -> (1,C).   dx_ij += dy_j.
Var sum_over_rows(Var x) {
  MatMap y = tape().new_value(1, x.cols());
  y = x.val().colwise().sum();
  return make_op("sum_over_rows", y, {x}, [x](const Node& n) { x.grad().rowwise() += n.gradient().row(0); });
}
SUHMO_REGISTER_OP("sum_over_rows");

/// y_j = mean_i x_ij (column means).   (R,C) -> (1,C).   dx_ij += dy_j / R.
Var mean_over_rows(Var x) {
  MatMap y = tape().new_value(1, x.cols());
  y = x.val().colwise().mean();
  return make_op("mean_over_rows", y, {x}, [x](const Node& n) {
    x.grad().rowwise() += n.gradient().row(0) / static_cast<Real>(x.rows());
  });
}
SUHMO_REGISTER_OP("mean_over_rows");

/// y_i = sum_j x_ij (row sums).   (R,C) -> (R,1).   dx_ij += dy_i.
Var sum_over_cols(Var x) {
  MatMap y = tape().new_value(x.rows(), 1);
  y = x.val().rowwise().sum();
  return make_op("sum_over_cols", y, {x}, [x](const Node& n) { x.grad().colwise() += n.gradient().col(0); });
}
SUHMO_REGISTER_OP("sum_over_cols");

/// y_i = mean_j x_ij (row means).   (R,C) -> (R,1).   dx_ij += dy_i / C.
Var mean_over_cols(Var x) {
  MatMap y = tape().new_value(x.rows(), 1);
  y = x.val().rowwise().mean();
  return make_op("mean_over_cols", y, {x}, [x](const Node& n) {
    x.grad().colwise() += n.gradient().col(0) / static_cast<Real>(x.cols());
  });
}
SUHMO_REGISTER_OP("mean_over_cols");

/// y_j = mean over every row i of the whole batch of x_ij, when the batch's rows are shared out
/// between processes (data-parallel training, equal R on every process): each computes its
/// column means and `across` replaces them by their mean over the processes (empty `across`:
/// one process, mean_over_rows).   (R,C) -> (1,C).   dx_ij += dy_j / R: the local part of the
/// derivative. The processes' gradients are averaged after the backward pass
/// (models/data_parallel.hpp), which supplies the remaining 1/N, so d(batch mean)/dx_ij =
/// 1/(N R) holds for the parameters' gradients as for every other batch-mean loss term.
Var batch_mean_over_rows(Var x, const ProcessMean& across) {
  MatMap y = tape().new_value(1, x.cols());
  y = x.val().colwise().mean();
  if (across) across(y.data(), static_cast<std::size_t>(y.size()));
  return make_op("batch_mean_over_rows", y, {x}, [x](const Node& n) {
    x.grad().rowwise() += n.gradient().row(0) / static_cast<Real>(x.rows());
  });
}
SUHMO_REGISTER_OP("batch_mean_over_rows");

}  // namespace ad
SUHMO_END
