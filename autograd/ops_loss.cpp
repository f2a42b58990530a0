// Loss terms. The hinge GAN loss (Lim & Ye 2017; used by SUHMo, paper §4.1):
//   L_D = mean relu(1 - D(real)) + mean relu(1 + D(fake)),   L_G = -mean D(fake).
#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace ad {

/// y = mean_i relu(1 - s_i).   ds_i += -dy [s_i < 1] / n.
Var hinge_real(Var s) {
  MatMap y = tape().new_value(1, 1);
  y(0, 0) = (Real(1) - s.val().array()).max(Real(0)).mean();
  return make_op("hinge_real", y, {s}, [s](const Node& n) {
    Real g = n.gradient()(0, 0) / static_cast<Real>(s.size());
    s.grad().array() -= g * (s.val().array() < Real(1)).template cast<Real>();
  });
}
SUHMO_REGISTER_OP("hinge_real");

/// y = mean_i relu(1 + s_i).   ds_i += dy [s_i > -1] / n.
Var hinge_fake(Var s) {
  MatMap y = tape().new_value(1, 1);
  y(0, 0) = (Real(1) + s.val().array()).max(Real(0)).mean();
  return make_op("hinge_fake", y, {s}, [s](const Node& n) {
    Real g = n.gradient()(0, 0) / static_cast<Real>(s.size());
    s.grad().array() += g * (s.val().array() > Real(-1)).template cast<Real>();
  });
}
SUHMO_REGISTER_OP("hinge_fake");

/// y = mean_ij (a_ij - b_ij)^2.   da += 2 (a - b) dy / n,  db -= 2 (a - b) dy / n.
Var mse(Var a, Var b) {
  SUHMO_CHECK_SHAPE(a.rows() == b.rows() && a.cols() == b.cols(), "mse", "shapes differ: " + shape_str(a) + " vs " + shape_str(b));
  MatMap y = tape().new_value(1, 1);
  y(0, 0) = (a.val() - b.val()).squaredNorm() / static_cast<Real>(a.size());
  return make_op("mse", y, {a, b}, [a, b](const Node& n) {
    Real g = Real(2) * n.gradient()(0, 0) / static_cast<Real>(a.size());
    if (a.requires_grad()) a.grad() += g * (a.val() - b.val());
    if (b.requires_grad()) b.grad() -= g * (a.val() - b.val());
  });
}
SUHMO_REGISTER_OP("mse");

}  // namespace ad
SUHMO_END
