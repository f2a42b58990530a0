// The configuration of a SUHMo model: architecture, ablation switches and the discriminator's
// window distribution. Saved in every checkpoint (as key=value text) so a run directory fully
// describes its model.
#pragma once

#include <optional>
#include <string>

#include "autograd/real.hpp"

SUHMO_BEGIN
namespace models {

enum class Variant { Rnn, Transformer };
enum class WindowMode {
  Random,  ///< paper eq. 3: tau ~ U{min_window..L}, t ~ U{0..L-tau}, a few draws per step (default)
  Grid,    ///< the authors' code: every window of tau in {5,10,20,40}, stride tau/2, equal weight per scale
  Full,    ///< no multi-scale: one window covering the whole sequence (ablation)
};

struct ModelConfig {
  Variant variant = Variant::Rnn;
  /// The sequence discriminators' kind; unset = the generator's variant (the paper pairs them).
  std::optional<Variant> d_variant;
  int hidden = 256;         ///< LSTM hidden size (G and sequence Ds), MLP and feed-forward width
  int embed = 256;          ///< Transformer G embedding width (paper: 1024)
  int embed_d = 128;        ///< Transformer D embedding width (paper: 128)
  int pred_len = 40;        ///< frames generated per training sequence
  int max_observed = 5;     ///< training gives 1..max_observed real frames before generating (paper: "up to 5")
  bool learned_init = true; ///< RNN G: initial [h|c] from an MLP of the first frame (code), else zeros
  bool pair_g = true;       ///< pair mixing in G (batch-pool / batch-cross attention); false = one-sample G
  bool joint_d = true;      ///< joint pair D; false = one-sample D (a second marginal D instead)
  bool delta = false;       ///< delta-based G baseline: offsets from the first frame instead of velocities
  bool adversarial = true;  ///< false = L2-only baseline (no discriminators trained or used)
  bool spectral_norm_d = true;   ///< spectral norm on the D MLP Linears (authors' code); keeps D from extrapolating
  bool spectral_norm_g = false;  ///< spectral norm on the G head (authors' code); off: it undoes the quiet start
  bool positional_encoding_d = false;  ///< sinusoidal encoding in the Transformer D (code: on, scale 0.02)
  /// Transformer G: each step attends to the last attention_window steps only (0 = all of
  /// them, as the paper). Bounded, generation costs the same per frame at frame 1000 as at 100;
  /// 64 covers every training window (2 + 5 + 40 frames) without a burn-in.
  int attention_window = 64;
  /// Anchor input (not in the paper): G also sees x_t - x_0, the displacement from the
  /// reference, at every step, so it can tell how far it has wandered long after its recurrent
  /// state has forgotten the first frame (velocity G only; the delta baseline has it already).
  bool anchor_input = false;
  /// Transformer G: the head sees [y, x, v] (and x - x0 with the anchor), the current frame next
  /// to the attention output, as the RNN head sees [h, x, v]. Without it, the frame reaches the
  /// head only through the embedding and three LayerNorms, and G learned to move at a quarter of
  /// the data's speed (docs/training.md). Not in the paper.
  bool head_skip = true;
  /// Mean reversion (not in the paper; 0 = off): x_t = x_{t-1} + G(...) - k (x_{t-1} - x_0).
  /// A leaky integrator: a small constant bias in G's velocities then settles at an offset of
  /// bias / k from the reference instead of growing without bound over hundreds of frames
  /// (training windows are 45 frames long, too short for D to see such a bias). Velocity G only.
  double mean_reversion = 0;
  /// Velocity modes (not in the paper; 0 = off): G's head gives K coefficients and the velocity
  /// is their combination of the K principal directions of real per-frame velocities (measured
  /// on training windows when the run starts, stored with G). Per-landmark errors then cannot
  /// pile up in directions real faces never move in, which is how free 136-dim velocities lose
  /// the face's shape over tens of frames. Velocity G only.
  int velocity_modes = 0;
  /// The discriminators see [x, velocity_scale v, acceleration_scale a]: per-frame velocities are
  /// ~100x smaller than positions in the unit square, so unscaled they barely register in D's
  /// first layer (and spectral norm keeps D from growing the weights to compensate). The trainer
  /// sets both from the data's RMS (so velocity and acceleration have the positions' spread) when
  /// they are 0; 1 = the authors' unscaled features.
  double velocity_scale = 0, acceleration_scale = 0;
  WindowMode windows = WindowMode::Random;
  int windows_per_step = 2;  ///< Random mode: window draws per D evaluation
  int min_window = 5;        ///< shortest window (paper grid starts at 5)

  Variant discriminator_variant() const { return d_variant.value_or(variant); }

  /// key=value lines; parse() accepts exactly what to_text() writes.
  std::string to_text() const;
  static ModelConfig parse(const std::string& text);
  /// Throws std::invalid_argument naming the field when a value is out of range.
  void validate() const;
};

const char* to_string(Variant v);
const char* to_string(WindowMode w);
Variant parse_variant(const std::string& s);
WindowMode parse_window_mode(const std::string& s);

}  // namespace models
SUHMO_END
