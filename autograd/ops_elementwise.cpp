// Element-wise ops. Shapes must match exactly; the only "broadcasts" are the named row-vector
// ops (add_rowvec, mul_rowvec), which is all a dense network needs.
#include <cmath>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace ad {

namespace {
void check_same(const char* op, const Var& a, const Var& b) {
  SUHMO_CHECK_SHAPE(a.rows() == b.rows() && a.cols() == b.cols(), op, "shapes differ: " + shape_str(a) + " vs " + shape_str(b));
}
void check_rowvec(const char* op, const Var& x, const Var& v) {
  SUHMO_CHECK_SHAPE(v.rows() == 1 && v.cols() == x.cols(), op,
              "needs a (1," + std::to_string(x.cols()) + ") row vector for " + shape_str(x) + ", got " + shape_str(v));
}
}  // namespace

/// y = a + b.   da += dy,  db += dy.
Var add(Var a, Var b) {
  check_same("add", a, b);
  MatMap y = tape().new_value(a.rows(), a.cols());
  y = a.val() + b.val();
  return make_op("add", y, {a, b}, [a, b](const Node& n) {
    if (a.requires_grad()) a.grad() += n.gradient();
    if (b.requires_grad()) b.grad() += n.gradient();
  });
}
SUHMO_REGISTER_OP("add");

/// y = a - b.   da += dy,  db -= dy.
Var sub(Var a, Var b) {
  check_same("sub", a, b);
  MatMap y = tape().new_value(a.rows(), a.cols());
  y = a.val() - b.val();
  return make_op("sub", y, {a, b}, [a, b](const Node& n) {
    if (a.requires_grad()) a.grad() += n.gradient();
    if (b.requires_grad()) b.grad() -= n.gradient();
  });
}
SUHMO_REGISTER_OP("sub");

/// y = a * b (Hadamard).   da += dy * b,  db += dy * a.
Var mul(Var a, Var b) {
  check_same("mul", a, b);
  MatMap y = tape().new_value(a.rows(), a.cols());
  y.array() = a.val().array() * b.val().array();
  return make_op("mul", y, {a, b}, [a, b](const Node& n) {
    if (a.requires_grad()) a.grad().array() += n.gradient().array() * b.val().array();
    if (b.requires_grad()) b.grad().array() += n.gradient().array() * a.val().array();
  });
}
SUHMO_REGISTER_OP("mul");

/// y = s a.   da += s dy.
Var scale(Var a, Real s) {
  MatMap y = tape().new_value(a.rows(), a.cols());
  y = s * a.val();
  return make_op("scale", y, {a}, [a, s](const Node& n) { a.grad() += s * n.gradient(); });
}
SUHMO_REGISTER_OP("scale");

/// y = a + s.   da += dy.
Var add_scalar(Var a, Real s) {
  MatMap y = tape().new_value(a.rows(), a.cols());
  y.array() = a.val().array() + s;
  return make_op("add_scalar", y, {a}, [a](const Node& n) { a.grad() += n.gradient(); });
}
SUHMO_REGISTER_OP("add_scalar");

/// y = x + 1 b.   x (R,C), b (1,C).   dx += dy,  db += sum over rows of dy.
Var add_rowvec(Var x, Var b) {
  check_rowvec("add_rowvec", x, b);
  MatMap y = tape().new_value(x.rows(), x.cols());
  y = x.val().rowwise() + b.val().row(0);
  return make_op("add_rowvec", y, {x, b}, [x, b](const Node& n) {
    if (x.requires_grad()) x.grad() += n.gradient();
    if (b.requires_grad()) b.grad() += n.gradient().colwise().sum();
  });
}
SUHMO_REGISTER_OP("add_rowvec");

/// y = x * 1 g.   x (R,C), g (1,C).   dx += dy * 1 g,  dg += sum over rows of dy * x.
Var mul_rowvec(Var x, Var g) {
  check_rowvec("mul_rowvec", x, g);
  MatMap y = tape().new_value(x.rows(), x.cols());
  y = x.val().array().rowwise() * g.val().row(0).array();
  return make_op("mul_rowvec", y, {x, g}, [x, g](const Node& n) {
    if (x.requires_grad()) x.grad().array() += n.gradient().array().rowwise() * g.val().row(0).array();
    if (g.requires_grad()) g.grad() += (n.gradient().array() * x.val().array()).matrix().colwise().sum();
  });
}
SUHMO_REGISTER_OP("mul_rowvec");

/// y = 1 / (1 + e^-x).   dx += dy y (1 - y).
Var sigmoid(Var x) {
  MatMap y = tape().new_value(x.rows(), x.cols());
  y.array() = Real(1) / (Real(1) + (-x.val().array()).exp());
  return make_op("sigmoid", y, {x}, [x](const Node& n) {
    x.grad().array() += n.gradient().array() * n.value().array() * (Real(1) - n.value().array());
  });
}
SUHMO_REGISTER_OP("sigmoid");

/// y = tanh x.   dx += dy (1 - y^2).
Var tanh(Var x) {
  MatMap y = tape().new_value(x.rows(), x.cols());
  y.array() = x.val().array().tanh();
  return make_op("tanh", y, {x}, [x](const Node& n) {
    x.grad().array() += n.gradient().array() * (Real(1) - n.value().array().square());
  });
}
SUHMO_REGISTER_OP("tanh");

/// y = max(x, 0).   dx += dy [x > 0]   (the kink at 0 gets derivative 0, as in PyTorch).
Var relu(Var x) {
  MatMap y = tape().new_value(x.rows(), x.cols());
  y.array() = x.val().array().max(Real(0));
  return make_op("relu", y, {x}, [x](const Node& n) {
    x.grad().array() += (x.val().array() > Real(0)).select(n.gradient().array(), Real(0));
  });
}
SUHMO_REGISTER_OP("relu");

/// y = x if x > 0 else slope x.   dx += dy (x > 0 ? 1 : slope).
Var leaky_relu(Var x, Real slope) {
  MatMap y = tape().new_value(x.rows(), x.cols());
  y.array() = (x.val().array() > Real(0)).select(x.val().array(), slope * x.val().array());
  return make_op("leaky_relu", y, {x}, [x, slope](const Node& n) {
    x.grad().array() += (x.val().array() > Real(0)).select(n.gradient().array(), slope * n.gradient().array());
  });
}
SUHMO_REGISTER_OP("leaky_relu");

/// y = e^x.   dx += dy y.
Var exp(Var x) {
  MatMap y = tape().new_value(x.rows(), x.cols());
  y.array() = x.val().array().exp();
  return make_op("exp", y, {x}, [x](const Node& n) { x.grad().array() += n.gradient().array() * n.value().array(); });
}
SUHMO_REGISTER_OP("exp");

/// y = ln x  (x > 0).   dx += dy / x.
Var log(Var x) {
  MatMap y = tape().new_value(x.rows(), x.cols());
  y.array() = x.val().array().log();
  return make_op("log", y, {x}, [x](const Node& n) { x.grad().array() += n.gradient().array() / x.val().array(); });
}
SUHMO_REGISTER_OP("log");

/// y = x^2.   dx += 2 x dy.
Var square(Var x) {
  MatMap y = tape().new_value(x.rows(), x.cols());
  y.array() = x.val().array().square();
  return make_op("square", y, {x}, [x](const Node& n) {
    x.grad().array() += Real(2) * x.val().array() * n.gradient().array();
  });
}
SUHMO_REGISTER_OP("square");

}  // namespace ad
SUHMO_END
