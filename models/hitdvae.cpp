#include "models/hitdvae.hpp"

#include <string>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace models {

namespace {
std::vector<nn::TransformerLayer> make_layers(ad::ParamStore& store, const std::string& name, const ModelConfig& c, nn::Rng& rng) {
  std::vector<nn::TransformerLayer> layers;
  layers.reserve(static_cast<std::size_t>(c.vae_layers));
  for (int i = 0; i < c.vae_layers; ++i) layers.emplace_back(store, name + "." + std::to_string(i), c.embed, c.hidden, false, rng);
  return layers;
}

nn::MLP gaussian_head(ad::ParamStore& store, const std::string& name, Index in, const ModelConfig& c, nn::Rng& rng) {
  return nn::MLP(store, name, {in, c.hidden, 2 * c.latent}, rng, {false, Real(0.2), nn::Init::TorchDefault, false});
}

Var zeros(Index rows, Index cols) {
  MatMap z = ad::tape().new_value(rows, cols);
  z.setZero();
  return ad::tape().constant(z);
}
}  // namespace

HitDvaeGenerator::HitDvaeGenerator(const ModelConfig& c, nn::Rng& rng)
    : config_(c),
      velocity_scale_(c.velocity_scale > 0 ? static_cast<Real>(c.velocity_scale) : Real(1)),
      embed_posterior_(store_, "posterior.embed", 2 * kFrameDim, c.embed, rng),
      posterior_layers_(make_layers(store_, "posterior.layers", c, rng)),
      posterior1_(gaussian_head(store_, "posterior.level1", c.embed, c, rng)),
      posterior2_(gaussian_head(store_, "posterior.level2", c.embed + c.latent, c, rng)),
      embed_trunk_(store_, "trunk.embed", 2 * kFrameDim + 2 * c.latent, c.embed, rng),
      trunk_layers_(make_layers(store_, "trunk.layers", c, rng)),
      prior1_(gaussian_head(store_, "prior.level1", c.embed, c, rng)),
      prior2_(gaussian_head(store_, "prior.level2", c.embed + c.latent, c, rng)),
      decoder_(store_, "decoder", {c.embed + 2 * c.latent, c.hidden, c.hidden, kFrameDim}, rng,
               {false, Real(0.2), nn::Init::TorchDefault, false}),
      posterior_pe_(nn::sinusoidal_encoding(c.pred_len + 1, c.embed)) {}

HitDvaeGenerator::Gaussian HitDvaeGenerator::split(Var out) const {
  return {ad::slice_cols(out, 0, config_.latent), ad::slice_cols(out, config_.latent, config_.latent)};
}

Var HitDvaeGenerator::trunk_input(Var x, Var v, Var z_prev) {
  return embed_trunk_(ad::concat_cols({x, ad::scale(v, velocity_scale_), z_prev}));
}

VariationalGenerator::Reconstruction HitDvaeGenerator::reconstruct(const std::vector<Var>& window, nn::Rng* noise) {
  const Index L = static_cast<Index>(window.size()) - 3;
  SUHMO_CHECK_SHAPE(L >= 1 && L <= config_.pred_len, "HitDvaeGenerator::reconstruct",
                    "needs 2 history frames, the reference and 1..pred_len = " + std::to_string(config_.pred_len) + " frames, got " +
                        std::to_string(window.size()) + " frames");
  const Index B = window[2].rows(), K = config_.latent;
  // Frames 0..L and their velocities (v_0 from the last history frame), time-major.
  std::vector<Var> xs(window.begin() + 2, window.end()), vs;
  for (std::size_t t = 2; t < window.size(); ++t) vs.push_back(ad::sub(window[t], window[t - 1]));
  Var x_all = ad::concat_rows(xs), v_all = ad::concat_rows(vs);  // ((L+1)*B, 136)

  // Posterior: bidirectional over frames 0..L; e_t for t = 1..L.
  Var p = ad::add(time_to_batch_major(embed_posterior_(ad::concat_cols({x_all, ad::scale(v_all, velocity_scale_)})), B, L + 1),
                  ad::tape().constant(posterior_pe_.replicate(B, 1)));
  for (nn::TransformerLayer& layer : posterior_layers_) p = layer(p, B, false);
  Var e = ad::slice_rows(batch_to_time_major(p, B, L + 1), B, L * B);
  Gaussian q1 = split(posterior1_(e));
  Var z1 = ad::gaussian_sample(q1.mu, q1.logvar, posterior_noise(L * B, K, noise));
  Gaussian q2 = split(posterior2_(ad::concat_cols({e, z1})));
  Var z2 = ad::gaussian_sample(q2.mu, q2.logvar, posterior_noise(L * B, K, noise));

  // Trunk over steps 1..L, step t fed frame t-1 and z_{t-1} (z_0 = 0): causal.
  Var z = ad::concat_cols({z1, z2});
  Var z_prev = L > 1 ? ad::concat_rows({zeros(B, 2 * K), ad::slice_rows(z, 0, (L - 1) * B)}) : zeros(B, 2 * K);
  Var x_prev = ad::slice_rows(x_all, 0, L * B), v_prev = ad::slice_rows(v_all, 0, L * B);
  Var h = time_to_batch_major(trunk_input(x_prev, v_prev, z_prev), B, L);
  for (nn::TransformerLayer& layer : trunk_layers_) h = layer(h, B, true);
  h = batch_to_time_major(h, B, L);

  Gaussian p1 = split(prior1_(h));
  Gaussian p2 = split(prior2_(ad::concat_cols({h, z1})));
  Var velocity = ad::scale(decoder_(ad::concat_cols({h, z1, z2})), Real(1) / velocity_scale_);
  Var predicted = ad::add(x_prev, velocity);
  Reconstruction r;
  for (Index t = 0; t < L; ++t) r.frames.push_back(ad::slice_rows(predicted, t * B, B));
  r.kl = ad::add(ad::kl_diag_gaussians(q1.mu, q1.logvar, p1.mu, p1.logvar), ad::kl_diag_gaussians(q2.mu, q2.logvar, p2.mu, p2.logvar));
  return r;
}

void HitDvaeGenerator::begin(Var x0, Var /*v0*/) {
  const Index rows = x0.rows();
  caches_.resize(trunk_layers_.size());
  for (nn::KVCache& c : caches_) c.reset(rows, config_.embed, 64, config_.attention_window);
  z_prev_.setZero(rows, 2 * config_.latent);
}

Var HitDvaeGenerator::step(Var x, Var v) {
  SUHMO_CHECK_SHAPE(!ad::tape().grad_enabled(), "HitDvaeGenerator::step", "is for generation: call it under NoGrad");
  const Index rows = x.rows(), K = config_.latent;
  Var h = trunk_input(x, v, ad::tape().constant(z_prev_));
  for (std::size_t i = 0; i < trunk_layers_.size(); ++i) h = trunk_layers_[i].decode(h, caches_[i]);
  Gaussian p1 = split(prior1_(h));
  Var z1 = ad::gaussian_sample(p1.mu, p1.logvar, standard_normal_noise(rows, K, noise_));
  Gaussian p2 = split(prior2_(ad::concat_cols({h, z1})));
  Var z2 = ad::gaussian_sample(p2.mu, p2.logvar, standard_normal_noise(rows, K, noise_));
  z_prev_.leftCols(K) = z1.val();
  z_prev_.rightCols(K) = z2.val();
  return ad::add(x, ad::scale(decoder_(ad::concat_cols({h, z1, z2})), Real(1) / velocity_scale_));
}

}  // namespace models
SUHMO_END
