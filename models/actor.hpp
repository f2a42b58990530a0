// ACTOR (Petrovich et al., ICCV 2021), adapted to head motion as in the SUHMo paper (§4.2):
// the action conditioning is replaced by the observed first frame.
//
// Encoder: tokens [μ-token, Σ-token, ref, e_1 .. e_L] with μ/Σ-token = a learned query + E_ref(x_0),
// ref = E_ref(x_0), e_t = E_in([x_t, s (x_t - x_0)]) (s = ModelConfig::velocity_scale: offsets
// from the reference are ~30x smaller than positions), plus sinusoidal positional encodings, then
// vae_layers Transformer layers; μ = W_μ o_0, log σ² = W_σ o_1 (latent wide).
// Decoder: queries PE(1..L) (time queries), cross-attending to a memory of two tokens
// [W_z z, D_ref(x_0)] through vae_layers decoder layers; x̂_t = x_0 + W_out q_t / s.
// Training: z = μ + σ ε; the trainer adds the reconstruction and KL(q(z|x) || N(0, I)).
//
// Generation: z ~ N(0, I) and one decoder pass give a window of L = pred_len frames. Longer
// sequences chain windows (chain_windows): the last frame generated becomes the reference of
// the next window, with a fresh z; without chaining, frame L+1 is an error.
//
// Simplified from the original: single-head attention (nn/attention.hpp), ReLU feed-forward,
// vae_layers (default 2) instead of 8 layers, a fixed window length instead of ACTOR's
// variable-length training.
#pragma once

#include <vector>

#include "models/variational.hpp"
#include "nn/transformer_layer.hpp"

SUHMO_BEGIN
namespace models {

class ActorGenerator final : public VariationalGenerator {
 public:
  ActorGenerator(const ModelConfig& config, nn::Rng& rng);

  Reconstruction reconstruct(const std::vector<Var>& window, nn::Rng* noise) override;

  void begin(Var x0, Var v0) override;
  Var step(Var x, Var v) override;
  void keep_state_off_tape() override {}  // the window is held as values
  void detach_history() override {}
  void seed_noise(std::uint64_t seed) override { noise_.seed(seed); }
  ad::ParamStore& params() override { return store_; }

  /// The encoder's posterior (μ, log σ²) of reconstruct()'s last call, (B, latent) each.
  Var last_mu() const { return last_mu_; }
  Var last_logvar() const { return last_logvar_; }
  /// The decoder: positions of frames 1..L (time-major, (L*B, 136)) given z (B, latent) and
  /// the reference x_0 (B, 136).
  Var decode(Var z, Var x0);

 private:
  void decode_window(const Mat& reference);

  ModelConfig config_;
  Real offset_scale_;
  ad::ParamStore store_;
  nn::Linear embed_in_, embed_ref_;
  ad::Parameter mu_query_, sigma_query_;
  std::vector<nn::TransformerLayer> encoder_;
  nn::Linear to_mu_, to_logvar_;
  nn::Linear latent_in_, decoder_ref_;
  std::vector<nn::TransformerLayer> decoder_;
  nn::Linear out_;
  Mat encoder_pe_, decoder_pe_;  // sinusoidal tables (L + 3, d) and (L, d)
  Var last_mu_, last_logvar_;

  // Generation: the current window's frames as values, (L, rows * 136), and how many were given out.
  nn::Rng noise_{1};
  Mat window_;
  Index rows_ = 0, next_ = 0;
};

}  // namespace models
SUHMO_END
