// Matrix products. ad::gemm does the work (Eigen's or oneDNN's kernels, autograd/gemm.hpp); the
// backward passes are two more GEMMs, accumulated straight into the input gradients.
#include <stdexcept>
#include <string>

#include "autograd/gemm.hpp"
#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace ad {

/// C = A B.   A (n,k), B (k,m), C (n,m).   dA += dC B^T,  dB += A^T dC.
Var matmul(Var a, Var b) {
  SUHMO_CHECK_SHAPE(a.cols() == b.rows(), "matmul", "inner sizes differ: " + shape_str(a) + " x " + shape_str(b));
  MatMap c = tape().new_value(a.rows(), b.cols());
  gemm(operand(a.val()), operand(b.val()), c, false);
  return make_op("matmul", c, {a, b}, [a, b](const Node& y) {
    if (a.requires_grad()) gemm(operand(y.gradient()), operand(b.val(), true), a.grad(), true);
    if (b.requires_grad()) gemm(operand(a.val(), true), operand(y.gradient()), b.grad(), true);
  });
}
SUHMO_REGISTER_OP("matmul");

/// C = A B^T.   A (n,k), B (m,k), C (n,m).   dA += dC B,  dB += dC^T A.
Var matmul_nt(Var a, Var b) {
  SUHMO_CHECK_SHAPE(a.cols() == b.cols(), "matmul_nt", "inner sizes differ: " + shape_str(a) + " x " + shape_str(b) + "^T");
  MatMap c = tape().new_value(a.rows(), b.rows());
  gemm(operand(a.val()), operand(b.val(), true), c, false);
  return make_op("matmul_nt", c, {a, b}, [a, b](const Node& y) {
    if (a.requires_grad()) gemm(operand(y.gradient()), operand(b.val()), a.grad(), true);
    // dB += dC^T A: deferred and batched over all uses of a parameter within the sweep.
    if (b.requires_grad()) tape().accumulate_weight_grad(b, y.grad, y.cols, a.val().data(), a.cols(), a.rows());
  });
}
SUHMO_REGISTER_OP("matmul_nt");

/// C = A^T B.   A (k,n), B (k,m), C (n,m).   dA += B dC^T,  dB += A dC.
Var matmul_tn(Var a, Var b) {
  SUHMO_CHECK_SHAPE(a.rows() == b.rows(), "matmul_tn", "inner sizes differ: " + shape_str(a) + "^T x " + shape_str(b));
  MatMap c = tape().new_value(a.cols(), b.cols());
  gemm(operand(a.val(), true), operand(b.val()), c, false);
  return make_op("matmul_tn", c, {a, b}, [a, b](const Node& y) {
    if (a.requires_grad()) gemm(operand(b.val()), operand(y.gradient(), true), a.grad(), true);
    if (b.requires_grad()) gemm(operand(a.val()), operand(y.gradient()), b.grad(), true);
  });
}
SUHMO_REGISTER_OP("matmul_tn");

/// Y = X W^T + 1 b.   X (n,k), W (m,k), b (1,m), Y (n,m).
/// dX += dY W,  dW += dY^T X (deferred like matmul_nt's),  db += sum over rows of dY.
Var linear(Var x, Var w, Var b) {
  SUHMO_CHECK_SHAPE(x.cols() == w.cols(), "linear", "inner sizes differ: " + shape_str(x) + " x " + shape_str(w) + "^T");
  SUHMO_CHECK_SHAPE(b.rows() == 1 && b.cols() == w.rows(), "linear",
                    "bias " + shape_str(b) + " must be (1," + std::to_string(w.rows()) + ")");
  MatMap y = tape().new_value(x.rows(), w.rows());
  y.rowwise() = b.val().row(0);
  gemm(operand(x.val()), operand(w.val(), true), y, true);
  return make_op("linear", y, {x, w, b}, [x, w, b](const Node& n) {
    if (x.requires_grad()) gemm(operand(n.gradient()), operand(w.val()), x.grad(), true);
    if (w.requires_grad()) tape().accumulate_weight_grad(w, n.grad, n.cols, x.val().data(), x.cols(), x.rows());
    if (b.requires_grad()) b.grad() += n.gradient().colwise().sum();
  });
}
SUHMO_REGISTER_OP("linear");

/// Y = leaky_relu(X W^T + 1 b, slope), slope >= 0.   Shapes as linear's.
/// With P = X W^T + 1 b and dP = dY (Y > 0 ? 1 : slope): dX += dP W,  dW += dP^T X (deferred),
/// db += sum over rows of dP. For slope >= 0, Y > 0 exactly when P > 0, so the mask comes from Y
/// and P is never stored. dP overwrites dY in this node's own gradient buffer: nothing reads dY
/// after this backward, and the deferred dW product then reads dP from there.
Var linear_leaky_relu(Var x, Var w, Var b, Real slope) {
  SUHMO_CHECK_SHAPE(x.cols() == w.cols(), "linear_leaky_relu", "inner sizes differ: " + shape_str(x) + " x " + shape_str(w) + "^T");
  SUHMO_CHECK_SHAPE(b.rows() == 1 && b.cols() == w.rows(), "linear_leaky_relu",
                    "bias " + shape_str(b) + " must be (1," + std::to_string(w.rows()) + ")");
  if (!(slope >= Real(0))) throw std::invalid_argument("linear_leaky_relu: the slope must be >= 0 (got " + std::to_string(slope) + ")");
  MatMap y = tape().new_value(x.rows(), w.rows());
  y.rowwise() = b.val().row(0);
  gemm(operand(x.val()), operand(w.val(), true), y, true);
  y.array() = (y.array() > Real(0)).select(y.array(), slope * y.array());
  return make_op("linear_leaky_relu", y, {x, w, b}, [x, w, b, slope](const Node& n) {
    MatMap dp = n.gradient();
    dp.array() = (n.value().array() > Real(0)).select(dp.array(), slope * dp.array());
    if (x.requires_grad()) gemm(operand(dp), operand(w.val()), x.grad(), true);
    if (w.requires_grad()) tape().accumulate_weight_grad(w, n.grad, n.cols, x.val().data(), x.cols(), x.rows());
    if (b.requires_grad()) b.grad() += dp.colwise().sum();
  });
}
SUHMO_REGISTER_OP("linear_leaky_relu");

}  // namespace ad
SUHMO_END
