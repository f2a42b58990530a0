#include "losses/gradient_penalty.hpp"

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace losses {

std::vector<ad::Var> perturbed_inputs(const std::vector<ad::Var>& features, double step, data::Rng& rng) {
  std::vector<ad::Var> out;
  out.reserve(features.size());
  for (const ad::Var& x : features) {
    MatMap direction = ad::tape().new_value(x.rows(), x.cols());
    for (Index i = 0; i < direction.rows(); ++i)
      for (Index j = 0; j < direction.cols(); ++j) direction(i, j) = Real(step * data::normal(rng));
    out.push_back(ad::add(x, ad::tape().constant(direction)));
  }
  return out;
}

ad::Var finite_difference_r1(const Scores& clean, const Scores& perturbed, double step, double gamma) {
  const Real weight = static_cast<Real>(gamma / (2 * step * step));
  auto stream = [&](ad::Var c, ad::Var p) { return ad::scale(ad::mse(p, c), weight); };
  return ad::add(ad::add(stream(clean.frame, perturbed.frame), stream(clean.marginal, perturbed.marginal)),
                 stream(clean.joint, perturbed.joint));
}

}  // namespace losses
SUHMO_END
