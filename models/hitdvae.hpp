// HiT-DVAE (Bie et al., 2022), a dynamical VAE with a latent z_t per frame, adapted to head
// motion from one reference frame as the SUHMo paper compares it. Two latent levels per step,
// z_t = (z¹_t, z²_t), each `latent` wide:
//   posterior  q(z¹_t | x_0..L) q(z²_t | z¹_t, x_0..L): a bidirectional Transformer over the tokens
//              E([x_t, s v_t]) + PE(t), t = 0..L, gives e_t; MLPs of e_t and [e_t, z¹_t];
//   trunk      h_t = causal Transformer over the tokens E'([x_{t-1}, s v_{t-1}, z_{t-1}]) (z_0 = 0),
//              so h_t sums up x_<t and z_<t;
//   prior      p(z¹_t | h_t) p(z²_t | z¹_t, h_t): MLPs of h_t and [h_t, z¹_t];
//   decoder    x_t = x_{t-1} + MLP([h_t, z¹_t, z²_t]) / s, i.e. p(x_t | z_≤t, x_<t).
// (s = ModelConfig::velocity_scale: per-frame velocities are ~30x smaller than positions.)
// Training (teacher-forced): z_t ~ q, the trainer adds the reconstruction and the KL term
// KL(q(z¹_t) || p(z¹_t)) + KL(q(z²_t | z¹_t) || p(z²_t | z¹_t)) averaged over steps and sequences.
// Generation samples the prior step by step, the trunk decoding with key/value caches of the
// last attention_window steps, so it runs for any number of frames at a constant cost per frame.
//
// Simplified from the original: the posterior is mean-field in time given x (q(z_t | x_0..L), no
// z_<t in it); two latent levels with single-head attention and vae_layers layers per
// Transformer; no positional encoding in the causal trunk (as SUHMo's Transformer G: the causal
// mask orders the steps, and generation can outrun any table).
#pragma once

#include <vector>

#include "models/variational.hpp"
#include "nn/transformer_layer.hpp"

SUHMO_BEGIN
namespace models {

class HitDvaeGenerator final : public VariationalGenerator {
 public:
  HitDvaeGenerator(const ModelConfig& config, nn::Rng& rng);

  Reconstruction reconstruct(const std::vector<Var>& window, nn::Rng* noise) override;

  void begin(Var x0, Var v0) override;
  Var step(Var x, Var v) override;
  void keep_state_off_tape() override {}  // the caches and the last latent are values
  void detach_history() override {}
  void seed_noise(std::uint64_t seed) override { noise_.seed(seed); }
  ad::ParamStore& params() override { return store_; }

 private:
  struct Gaussian {
    Var mu, logvar;
  };
  /// Splits an MLP's (R, 2*latent) output into the mean and log-variance.
  Gaussian split(Var out) const;
  Var trunk_input(Var x, Var v, Var z_prev);

  ModelConfig config_;
  Real velocity_scale_;
  ad::ParamStore store_;
  nn::Linear embed_posterior_;
  std::vector<nn::TransformerLayer> posterior_layers_;
  nn::MLP posterior1_, posterior2_;
  nn::Linear embed_trunk_;
  std::vector<nn::TransformerLayer> trunk_layers_;
  nn::MLP prior1_, prior2_;
  nn::MLP decoder_;
  Mat posterior_pe_;  // (L + 1, d)

  // Generation state, off the tape.
  nn::Rng noise_{1};
  std::vector<nn::KVCache> caches_;
  Mat z_prev_;
};

}  // namespace models
SUHMO_END
