#include "losses/d_augment.hpp"

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace losses {


Augmented augment_for_discriminators(const std::vector<ad::Var>& positions, const DiscriminatorAugment& o, data::Rng& rng) {
  Augmented out{positions, 0};
  if (o.probability <= 0 || positions.empty()) return out;
  const Index B = positions[0].rows();
  ad::check_shape(B % 2 == 0, "augment_for_discriminators", "needs pairs of sequences (an even batch)");
  MatMap pose = ad::tape().new_value(B, 4);
  pose.setZero();  // identity: e^0 R(0) x + 0
  std::vector<bool> chosen(static_cast<std::size_t>(B), false);
  for (Index k = 0; k < B / 2; ++k) {
    if (!data::bernoulli(rng, o.probability)) continue;
    const double s = data::uniform(rng, -o.max_log_scale, o.max_log_scale);
    const double angle = data::uniform(rng, -o.max_angle, o.max_angle);
    const double tx = data::uniform(rng, -o.max_shift, o.max_shift), ty = data::uniform(rng, -o.max_shift, o.max_shift);
    for (Index m = 0; m < 2; ++m) {
      pose.row(2 * k + m) << Real(s), Real(angle), Real(tx), Real(ty);
      chosen[static_cast<std::size_t>(2 * k + m)] = true;
    }
    out.transformed += 2;
  }
  const ad::Var transform = ad::tape().constant(pose);
  for (ad::Var& x : out.positions) {
    // About the square's centre, so a rotation or scale does not also move the face away.
    ad::Var y = ad::add_scalar(ad::similarity_transform(ad::add_scalar(x, Real(-0.5)), transform), Real(0.5));
    if (o.noise > 0) {
      MatMap n = ad::tape().new_value(x.rows(), x.cols());
      for (Index b = 0; b < B; ++b)
        for (Index j = 0; j < x.cols(); ++j) n(b, j) = chosen[static_cast<std::size_t>(b)] ? Real(data::normal(rng, 0, o.noise)) : Real(0);
      y = ad::add(y, ad::tape().constant(n));
    }
    x = y;
  }
  return out;
}

}  // namespace losses
SUHMO_END
