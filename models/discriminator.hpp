// SUHMo discriminators (paper §3.2-3.5): a frame D on single frames, and window-based
// multi-scale sequence Ds, one marginal and one joint (pair) D, each an LSTM or a Transformer
// with a class token. D_S(x) = E_{tau,t} D_M(x_{t:t+tau}) (eq. 3), estimated on windows drawn
// per step (or the code's deterministic grid, or one full-length window for the ablation).
//
// Sequences are vectors of per-frame features (B, 408) = [position | velocity | acceleration],
// computed by sequence_features() with one definition for real and generated data.
#pragma once

#include <memory>
#include <vector>

#include "losses/scores.hpp"
#include "models/generator.hpp"

SUHMO_BEGIN
namespace models {

/// Features of frames 2.. of `positions` (each (B,136)): [x_t, x_t - x_{t-1}, (x_t - x_{t-1}) -
/// (x_{t-1} - x_{t-2})]. The two leading frames are history that only defines the derivatives
/// of the first returned frame. The same function serves real and generated sequences.
std::vector<Var> sequence_features(const std::vector<Var>& positions);

struct Window {
  int start, length;
  Real weight;  // weights of one evaluation sum to 1
};

/// Windows over a sequence of `length` frames for one D evaluation.
std::vector<Window> draw_windows(const ModelConfig& config, int length, nn::Rng& rng);

/// A marginal or joint sequence D: scores windows of a feature sequence. One implementation per
/// Variant (LstmSequenceDiscriminator, TransformerSequenceDiscriminator).
class SequenceDiscriminator : public nn::Module {
 public:
  virtual ~SequenceDiscriminator() = default;
  /// Scores of one window: (B,1) for a marginal D, (B/2,1) for a joint D.
  Var score(const std::vector<Var>& features, const Window& window);

 protected:
  SequenceDiscriminator(ad::ParamStore& store, const std::string& name, bool joint) : Module(store, name), joint_(joint) {}
  /// Scores a window given time-major, (steps*batch, 408) with row t*batch + b.
  virtual Var score_time_major(Var time_major, Index steps, Index batch) = 0;

  const bool joint_;
};

/// An LSTM over the window, then an MLP head on the last hidden state (a joint D pools the
/// pair's encodings first).
class LstmSequenceDiscriminator final : public SequenceDiscriminator {
 public:
  LstmSequenceDiscriminator(ad::ParamStore& store, const std::string& name, const ModelConfig& config, bool joint, nn::Rng& rng);

 private:
  Var score_time_major(Var time_major, Index steps, Index batch) override;

  nn::LSTM lstm_;
  nn::MLP head_;
};

/// A class token and one self-attention block over the window, an MLP head on the token (a
/// joint D pools the pair after self-attention).
class TransformerSequenceDiscriminator final : public SequenceDiscriminator {
 public:
  TransformerSequenceDiscriminator(ad::ParamStore& store, const std::string& name, const ModelConfig& config, bool joint,
                                   nn::Rng& rng);

 private:
  Var score_time_major(Var time_major, Index steps, Index batch) override;
  ad::Parameter new_class_token(Index width, nn::Rng& rng);

  // Declared in the order the parameters are created (and the rng consumed): checkpoints
  // store parameters in that order.
  Index embed_dim_;
  bool positional_encoding_;
  nn::Linear embed_;
  nn::Attention attention_;
  nn::LayerNorm ln_att_, ln_ff_;
  nn::MLP ff_;
  ad::Parameter class_token_;
  nn::MLP head_;
};

/// The sequence D of `config.discriminator_variant()`.
std::unique_ptr<SequenceDiscriminator> make_sequence_discriminator(ad::ParamStore& store, const std::string& name,
                                                                   const ModelConfig& config, bool joint, nn::Rng& rng);

using losses::Scores;

class Discriminators {
 public:
  Discriminators(const ModelConfig& config, nn::Rng& rng);
  /// Scores a batch: `features` are frames 0..L-1 of the sequence (observed then generated);
  /// the frame D sees frames first_generated.. only.
  Scores score(const std::vector<Var>& features, int first_generated, const std::vector<Window>& windows);
  ad::ParamStore& params() { return store_; }

 private:
  Var scaled(Var features) const;

  ModelConfig config_;
  Mat input_scale_;  // (1,408): 1 for positions, the velocity and acceleration scales after
  ad::ParamStore store_;
  nn::MLP frame_;
  std::unique_ptr<SequenceDiscriminator> marginal_, joint_;
};

}  // namespace models
SUHMO_END
