// The interface of the variational baselines (ACTOR, HiT-DVAE): a Generator, driven frame by
// frame for generation like SUHMo's, that also reconstructs a training window through its
// approximate posterior for the VAE objective (models/vae_trainer.hpp).
#pragma once

#include <vector>

#include "models/generator.hpp"

SUHMO_BEGIN
namespace models {

class VariationalGenerator : public Generator {
 public:
  struct Reconstruction {
    std::vector<Var> frames;  ///< predictions of the window's frames 1..L, (B,136) each
    Var kl;                   ///< the KL term (1,1), already averaged as the model defines it
  };
  /// `window`: 2 history frames, the reference frame x_0, then frames 1..L to reconstruct, each
  /// (B,136) in the unit square of the window. Latent noise is drawn from `noise`; without one
  /// (nullptr) every latent is its posterior mean (z = μ; a level conditioned on another takes its
  /// mean given the other's), the deterministic reconstruction.
  virtual Reconstruction reconstruct(const std::vector<Var>& window, nn::Rng* noise) = 0;
};

/// A (rows, cols) tape constant of independent N(0, 1) draws. Only the generator's state is
/// consumed (no distribution object survives the call), so a checkpointed generator resumes it.
Var standard_normal_noise(Index rows, Index cols, nn::Rng& rng);

/// The noise of a posterior sample: standard_normal_noise from `rng`, or zeros without one.
Var posterior_noise(Index rows, Index cols, nn::Rng* rng);

/// Reorders rows between time-major (row t*B + b) and batch-major (row b*T + t) layouts of B
/// sequences of T steps: the attention layers want batch-major, per-frame lists are time-major.
Var time_to_batch_major(Var x, Index batch, Index steps);
Var batch_to_time_major(Var x, Index batch, Index steps);

}  // namespace models
SUHMO_END
