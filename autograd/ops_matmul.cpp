// Matrix products. Eigen's GEMM does the work (and its OpenMP threads under -fopenmp); the
// backward passes are two more GEMMs, accumulated straight into the input gradients.
#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace ad {

/// C = A B.   A (n,k), B (k,m), C (n,m).   dA += dC B^T,  dB += A^T dC.
Var matmul(Var a, Var b) {
  check_shape(a.cols() == b.rows(), "matmul", "inner sizes differ: " + shape_str(a) + " x " + shape_str(b));
  MatMap c = tape().new_value(a.rows(), b.cols());
  c.noalias() = a.val() * b.val();
  return make_op("matmul", c, {a, b}, [a, b](const Node& y) {
    if (a.requires_grad()) a.grad().noalias() += y.gradient() * b.val().transpose();
    if (b.requires_grad()) b.grad().noalias() += a.val().transpose() * y.gradient();
  });
}
SUHMO_REGISTER_OP("matmul");

/// C = A B^T.   A (n,k), B (m,k), C (n,m).   dA += dC B,  dB += dC^T A.
Var matmul_nt(Var a, Var b) {
  check_shape(a.cols() == b.cols(), "matmul_nt", "inner sizes differ: " + shape_str(a) + " x " + shape_str(b) + "^T");
  MatMap c = tape().new_value(a.rows(), b.rows());
  c.noalias() = a.val() * b.val().transpose();
  return make_op("matmul_nt", c, {a, b}, [a, b](const Node& y) {
    if (a.requires_grad()) a.grad().noalias() += y.gradient() * b.val();
    if (b.requires_grad()) b.grad().noalias() += y.gradient().transpose() * a.val();
  });
}
SUHMO_REGISTER_OP("matmul_nt");

/// C = A^T B.   A (k,n), B (k,m), C (n,m).   dA += B dC^T,  dB += A dC.
Var matmul_tn(Var a, Var b) {
  check_shape(a.rows() == b.rows(), "matmul_tn", "inner sizes differ: " + shape_str(a) + "^T x " + shape_str(b));
  MatMap c = tape().new_value(a.cols(), b.cols());
  c.noalias() = a.val().transpose() * b.val();
  return make_op("matmul_tn", c, {a, b}, [a, b](const Node& y) {
    if (a.requires_grad()) a.grad().noalias() += b.val() * y.gradient().transpose();
    if (b.requires_grad()) b.grad().noalias() += a.val() * y.gradient();
  });
}
SUHMO_REGISTER_OP("matmul_tn");

}  // namespace ad
SUHMO_END
