#include "losses/d_augment.hpp"

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace losses {


Augmented augment_for_discriminators(const std::vector<ad::Var>& positions, const DiscriminatorAugment& o, data::Rng& rng,
                                     BatchRows rows) {
  Augmented out{positions, 0};
  if (o.probability <= 0 || positions.empty()) return out;
  const Index held = positions[0].rows();
  const Index B = rows.batch > 0 ? rows.batch : held;
  ad::check_shape(B % 2 == 0 && rows.first % 2 == 0 && rows.first >= 0 && rows.first + held <= B, "augment_for_discriminators",
                  "needs pairs of sequences (an even batch, held from an even row)");
  MatMap pose = ad::tape().new_value(held, 4);
  pose.setZero();  // identity: e^0 R(0) x + 0
  std::vector<bool> chosen(static_cast<std::size_t>(B), false);
  auto is_held = [&](Index b) { return b >= rows.first && b < rows.first + held; };
  for (Index k = 0; k < B / 2; ++k) {
    if (!data::bernoulli(rng, o.probability)) continue;
    const double s = data::uniform(rng, -o.max_log_scale, o.max_log_scale);
    const double angle = data::uniform(rng, -o.max_angle, o.max_angle);
    const double tx = data::uniform(rng, -o.max_shift, o.max_shift), ty = data::uniform(rng, -o.max_shift, o.max_shift);
    for (Index m = 0; m < 2; ++m) {
      const Index b = 2 * k + m;
      chosen[static_cast<std::size_t>(b)] = true;
      if (!is_held(b)) continue;
      pose.row(b - rows.first) << Real(s), Real(angle), Real(tx), Real(ty);
      out.transformed += 1;
    }
  }
  const ad::Var transform = ad::tape().constant(pose);
  for (ad::Var& x : out.positions) {
    // About the square's centre, so a rotation or scale does not also move the face away.
    ad::Var y = ad::add_scalar(ad::similarity_transform(ad::add_scalar(x, Real(-0.5)), transform), Real(0.5));
    if (o.noise > 0) {
      MatMap n = ad::tape().new_value(held, x.cols());
      n.setZero();
      for (Index b = 0; b < B; ++b)
        for (Index j = 0; j < x.cols(); ++j)
          if (chosen[static_cast<std::size_t>(b)]) {
            const Real draw = Real(data::normal(rng, 0, o.noise));
            if (is_held(b)) n(b - rows.first, j) = draw;
          }
      y = ad::add(y, ad::tape().constant(n));
    }
    x = y;
  }
  return out;
}

}  // namespace losses
SUHMO_END
