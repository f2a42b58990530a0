#include "nn/linear.hpp"

#include <cmath>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace nn {

Linear::Linear(ParamStore& store, const std::string& name, Index in, Index out, Rng& rng, LinearOptions options)
    : Module(store, name), in_(in), out_(out), options_(options) {
  weight_ = add_param("weight", out, in);
  // PyTorch: kaiming_uniform_(a=sqrt(5)) on the weight is U(-1/sqrt(in), 1/sqrt(in)); the bias
  // uses the same bound.
  const Real bound = Real(1) / std::sqrt(static_cast<Real>(in));
  if (options.init == Init::KaimingNormal)
    fill_normal(weight_.value(), std::sqrt(Real(2) / static_cast<Real>(in)), rng);
  else
    fill_uniform(weight_.value(), bound, rng);
  if (options.bias) {
    bias_ = add_param("bias", 1, out);
    fill_uniform(bias_.value(), bound, rng);
  }
  if (options.spectral_norm) {
    u_ = add_param("weight_u", 1, out);
    fill_normal(u_.value(), Real(1), rng);
    u_.value() /= u_.value().norm() + Real(1e-12);
  }
}

Var Linear::effective_weight() {
  Var w = weight_.var();
  if (!options_.spectral_norm) return w;
  // One power iteration, only while training (gradients on), as PyTorch's training forward.
  ConstMatMap W(weight_.value().data(), out_, in_);
  Real* v = ad::tape().scratch(in_);
  MatMap vm(v, 1, in_), um = u_.value();
  vm.noalias() = um * W;
  vm /= vm.norm() + Real(1e-12);
  if (ad::tape().grad_enabled()) {
    um.noalias() = vm * W.transpose();
    um /= um.norm() + Real(1e-12);
  }
  Real* u = ad::tape().scratch(out_);
  MatMap(u, 1, out_) = um;
  return spectral_normalize(w, u, v);
}

Var Linear::operator()(Var x) {
  SUHMO_CHECK_SHAPE(x.cols() == in_, "Linear", name() + " expects " + std::to_string(in_) + " input columns, got " + ad::shape_str(x));
  return options_.bias ? ad::linear(x, effective_weight(), bias_.var()) : ad::matmul_nt(x, effective_weight());
}

Var Linear::with_leaky_relu(Var x, Real slope) {
  if (!options_.bias || !(slope >= Real(0))) return ad::leaky_relu((*this)(x), slope);
  SUHMO_CHECK_SHAPE(x.cols() == in_, "Linear", name() + " expects " + std::to_string(in_) + " input columns, got " + ad::shape_str(x));
  return ad::linear_leaky_relu(x, effective_weight(), bias_.var(), slope);
}

Var spectral_normalize(Var w, const Real* u, const Real* v) {
  ConstMatMap U(u, 1, w.rows()), V(v, 1, w.cols());
  const Real sigma = (U * w.val() * V.transpose())(0, 0);
  MatMap y = ad::tape().new_value(w.rows(), w.cols());
  y = w.val() / sigma;
  return ad::make_op("spectral_normalize", y, {w}, [w, u, v, sigma](const ad::Node& n) {
    ConstMatMap U(u, 1, w.rows()), V(v, 1, w.cols());
    const Real inner = (n.gradient().array() * w.val().array()).sum();
    w.grad() += n.gradient() / sigma;
    w.grad().noalias() -= (inner / (sigma * sigma)) * U.transpose() * V;
  });
}
SUHMO_REGISTER_OP("spectral_normalize");

}  // namespace nn
SUHMO_END
