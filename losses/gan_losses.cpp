#include "losses/gan_losses.hpp"

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace losses {

Var discriminator_hinge(const Scores& real, const Scores& fake) {
  Var loss = ad::add(ad::hinge_real(real.frame), ad::hinge_fake(fake.frame));
  loss = ad::add(loss, ad::add(ad::hinge_real(real.marginal), ad::hinge_fake(fake.marginal)));
  return ad::add(loss, ad::add(ad::hinge_real(real.joint), ad::hinge_fake(fake.joint)));
}

Var generator_adversarial(const Scores& fake) {
  Var sum = ad::add(ad::add(ad::mean_all(fake.frame), ad::mean_all(fake.marginal)), ad::mean_all(fake.joint));
  return ad::neg(sum);
}

Var feature_l2(const std::vector<Var>& fake, const std::vector<Var>& real) {
  return ad::scale(ad::mse(ad::concat_rows(fake), ad::concat_rows(real)), Real(2));
}

}  // namespace losses
SUHMO_END
