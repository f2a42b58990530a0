// SUHMo discriminators (paper §3.2-3.5): a frame D on single frames, and window-based
// multi-scale sequence Ds, one marginal and one joint (pair) D, each an LSTM or a Transformer
// with a class token. D_S(x) = E_{tau,t} D_M(x_{t:t+tau}) (eq. 3), estimated on windows drawn
// per step (or the code's deterministic grid, or one full-length window for the ablation).
//
// Sequences are vectors of per-frame features (B, 408) = [position | velocity | acceleration],
// computed by sequence_features() with one definition for real and generated data.
#pragma once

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

class SequenceDiscriminator : public nn::Module {
 public:
  SequenceDiscriminator(ad::ParamStore& store, const std::string& name, const ModelConfig& config, bool joint, nn::Rng& rng);
  /// Scores of one window: (B,1) for a marginal D, (B/2,1) for a joint D.
  Var score(const std::vector<Var>& features, const Window& window);

 private:
  Var score_rnn(Var time_major, Index steps, Index batch);
  Var score_transformer(Var time_major, Index steps, Index batch);

  ModelConfig config_;
  bool joint_;
  // RNN variant
  std::unique_ptr<nn::LSTM> lstm_;
  // Transformer variant
  std::unique_ptr<nn::Linear> embed_;
  std::unique_ptr<nn::Attention> attention_;
  std::unique_ptr<nn::LayerNorm> ln_att_, ln_ff_;
  std::unique_ptr<nn::MLP> ff_;
  ad::Parameter class_token_;
  // Both
  std::unique_ptr<nn::MLP> head_;
};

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
  SequenceDiscriminator marginal_, joint_;
};

}  // namespace models
SUHMO_END
