#include "models/actor.hpp"

#include <stdexcept>
#include <string>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace models {

namespace {
std::vector<nn::TransformerLayer> make_layers(ad::ParamStore& store, const std::string& name, const ModelConfig& c, bool cross,
                                              nn::Rng& rng) {
  std::vector<nn::TransformerLayer> layers;
  layers.reserve(static_cast<std::size_t>(c.vae_layers));
  for (int i = 0; i < c.vae_layers; ++i) layers.emplace_back(store, name + "." + std::to_string(i), c.embed, c.hidden, cross, rng);
  return layers;
}

/// `table` (T, d) repeated for each of `batch` sequences, batch-major (batch*T, d).
Var tiled_encoding(const Mat& table, Index batch, Index steps) {
  MatMap out = ad::tape().new_value(batch * steps, table.cols());
  for (Index b = 0; b < batch; ++b) out.middleRows(b * steps, steps) = table.topRows(steps);
  return ad::tape().constant(out);
}

/// Row t of every sequence of a batch-major (batch*steps, d) matrix: (batch, d).
Var step_of_each(Var x, Index batch, Index steps, Index t) {
  Index* index = ad::tape().scratch_array<Index>(static_cast<std::size_t>(batch));
  for (Index b = 0; b < batch; ++b) index[b] = b * steps + t;
  return ad::gather_rows(x, index, batch);
}

/// x repeated `times` times as rows, (times*B, C): a per-sequence value for every time-major step.
Var repeated(Var x, Index times) { return ad::concat_rows(std::vector<Var>(static_cast<std::size_t>(times), x)); }
}  // namespace

ActorGenerator::ActorGenerator(const ModelConfig& c, nn::Rng& rng)
    : config_(c),
      offset_scale_(c.velocity_scale > 0 ? static_cast<Real>(c.velocity_scale) : Real(1)),
      embed_in_(store_, "encoder.embed", 2 * kFrameDim, c.embed, rng),
      embed_ref_(store_, "encoder.reference", kFrameDim, c.embed, rng),
      mu_query_(store_.add("encoder.mu_query", 1, c.embed)),
      sigma_query_(store_.add("encoder.sigma_query", 1, c.embed)),
      encoder_(make_layers(store_, "encoder.layers", c, false, rng)),
      to_mu_(store_, "encoder.to_mu", c.embed, c.latent, rng),
      to_logvar_(store_, "encoder.to_logvar", c.embed, c.latent, rng),
      latent_in_(store_, "decoder.latent", c.latent, c.embed, rng),
      decoder_ref_(store_, "decoder.reference", kFrameDim, c.embed, rng),
      decoder_(make_layers(store_, "decoder.layers", c, true, rng)),
      out_(store_, "decoder.out", c.embed, kFrameDim, rng),
      encoder_pe_(nn::sinusoidal_encoding(c.pred_len + 3, c.embed)),
      decoder_pe_(nn::sinusoidal_encoding(c.pred_len, c.embed)) {
  // ACTOR draws its distribution queries from N(0, 1).
  nn::fill_normal(mu_query_.value(), Real(1), rng);
  nn::fill_normal(sigma_query_.value(), Real(1), rng);
}

Var ActorGenerator::decode(Var z, Var x0) {
  const Index B = z.rows(), L = config_.pred_len;
  Var memory = time_to_batch_major(ad::concat_rows({latent_in_(z), decoder_ref_(x0)}), B, 2);
  Var q = tiled_encoding(decoder_pe_, B, L);
  for (nn::TransformerLayer& layer : decoder_) q = layer(q, B, false, memory);
  Var offsets = batch_to_time_major(out_(q), B, L);
  return ad::add(repeated(x0, L), ad::scale(offsets, Real(1) / offset_scale_));
}

VariationalGenerator::Reconstruction ActorGenerator::reconstruct(const std::vector<Var>& window, nn::Rng* noise) {
  const Index L = static_cast<Index>(window.size()) - 3;
  SUHMO_CHECK_SHAPE(L == config_.pred_len, "ActorGenerator::reconstruct",
                    "needs 2 history frames, the reference and pred_len = " + std::to_string(config_.pred_len) + " frames, got " +
                        std::to_string(window.size()) + " frames");
  const Index B = window[2].rows(), T = L + 3;
  Var x0 = window[2];
  Var x = ad::concat_rows(std::vector<Var>(window.begin() + 3, window.end()));  // (L*B, 136) time-major
  Var offsets = ad::scale(ad::sub(x, repeated(x0, L)), offset_scale_);
  Var frames = embed_in_(ad::concat_cols({x, offsets}));
  Var ref = embed_ref_(x0);
  Var tokens = ad::concat_rows({ad::add_rowvec(ref, mu_query_.var()), ad::add_rowvec(ref, sigma_query_.var()), ref, frames});
  Var h = ad::add(time_to_batch_major(tokens, B, T), tiled_encoding(encoder_pe_, B, T));
  for (nn::TransformerLayer& layer : encoder_) h = layer(h, B, false);
  last_mu_ = to_mu_(step_of_each(h, B, T, 0));
  last_logvar_ = to_logvar_(step_of_each(h, B, T, 1));
  Var z = ad::gaussian_sample(last_mu_, last_logvar_, posterior_noise(B, config_.latent, noise));
  Var decoded = decode(z, x0);
  Reconstruction r;
  for (Index t = 0; t < L; ++t) r.frames.push_back(ad::slice_rows(decoded, t * B, B));
  r.kl = ad::kl_standard_normal(last_mu_, last_logvar_);
  return r;
}

void ActorGenerator::decode_window(const Mat& reference) {
  ad::NoGrad no_grad;
  ad::TapeScope scope;
  Var z = standard_normal_noise(rows_, config_.latent, noise_);
  window_ = decode(z, ad::tape().constant(reference)).val();
  next_ = 0;
}

void ActorGenerator::begin(Var x0, Var /*v0*/) {
  rows_ = x0.rows();
  decode_window(x0.val());
}

Var ActorGenerator::step(Var x, Var /*v*/) {
  if (next_ == config_.pred_len) {
    if (!config_.chain_windows)
      throw std::invalid_argument("actor: the model generates at most pred_len = " + std::to_string(config_.pred_len) +
                                  " frames without chain_windows");
    decode_window(x.val());  // the frame just generated is the next window's reference
  }
  const Index t = next_++;
  return ad::tape().constant(window_.middleRows(t * rows_, rows_));
}

}  // namespace models
SUHMO_END
