// SUHMo generators (paper §3.1, §3.5): autoregressive, x_t = x_{t-1} + G(x_{0:t-1}), producing
// B sequences at once where rows 2k and 2k+1 are a pair that see each other.
//
// A generator is driven one frame at a time: begin() with the first frame of every sequence,
// then step() with the current frame (position and velocity) returns the next position. The
// same code trains (on the tape, teacher-forced through the observed frames) and generates
// (under NoGrad, where recurrent state lives outside the tape so each frame's tape can be
// discarded; see keep_state_off_tape()).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "models/config.hpp"
#include "nn/attention.hpp"
#include "nn/layers.hpp"
#include "nn/lstm.hpp"

SUHMO_BEGIN
namespace models {

using ad::Var;
constexpr Index kFrameDim = 136;      // 68 landmarks x (x, y)
constexpr Index kFeatureDim = 3 * kFrameDim;  // [position | velocity | acceleration]

class Generator {
 public:
  virtual ~Generator() = default;
  /// Starts B sequences from their first frame: x0, v0 (B,136).
  virtual void begin(Var x0, Var v0) = 0;
  /// Feeds frame t (position x, velocity v; (B,136)) and returns the position of frame t+1.
  virtual Var step(Var x, Var v) = 0;
  /// Copies the recurrent state out of the tape, so that the caller may rewind the tape before
  /// the next step (generation of long sequences in constant memory). NoGrad only.
  virtual void keep_state_off_tape() = 0;
  /// Makes the frames generated so far (under NoGrad) the constant past of the frames that
  /// follow with gradients enabled: the burn-in of rollout(). Gradients stop at the boundary.
  virtual void detach_history() = 0;
  virtual ad::ParamStore& params() = 0;
  /// Seeds the noise of generation (a seeded `suhmo generate` repeats itself). The variational
  /// baselines sample their latents from it; SUHMo's generators draw their per-step noise input
  /// (ModelConfig::noise_dim) from it, for rows 0.. of the batch.
  virtual void seed_noise(std::uint64_t seed) { seed_step_noise(seed, 0, 0); }
  /// Seeds the per-step noise input and says which rows of a batch this G runs: every step draws
  /// `total` rows of noise (0: the rollout's own) and uses rows [first, first + B), so that the
  /// processes of a data-parallel run, each with its share of the batch, draw one batch's noise.
  void seed_step_noise(std::uint64_t seed, Index first, Index total);
  /// Sets the velocity modes (ModelConfig::velocity_modes): (136, K), orthonormal columns.
  void set_velocity_basis(const Mat& basis);
  /// Sets the shape model of the pose + expression output space (models/shape_model.hpp): the
  /// train mean shape (1, 136), the expression basis (136, expression_modes) and the within-track
  /// spread (1, 2) of the log-scale and the rotation.
  void set_shape_model(const Mat& mean_shape, const Mat& expression_basis, const Mat& pose_spread);
  /// Sets the unit of each pose + expression coordinate's step (ModelConfig::scaled_steps):
  /// (1, 4 + expression_modes), positive.
  void set_step_spread(const Mat& step_spread);
  /// Sets the share of a reference's expression coefficients that is momentary expression
  /// (ModelConfig::expected_shape_reversion; models/shape_model.hpp, expression_share):
  /// (1, expression_modes), in (0, 1].
  void set_expression_share(const Mat& share);
  /// Sets the training frames' range of each expression coefficient against the mean shape
  /// (ModelConfig::expression_range; models/shape_model.hpp, coefficient_range): (2,
  /// expression_modes), row 0 the low end, row 1 the high end.
  void set_expression_range(const Mat& range);

 protected:
  /// Adds the model's constants (velocity modes, shape model) that `c` asks for to `store`.
  void add_constants(ad::ParamStore& store, const ModelConfig& c);
  /// The next frame from the head's output `out` and the current frame x: x + velocity (the
  /// landmark space, with the velocity modes and mean reversion), or decode(p + Δp) (the pose +
  /// expression space, whose state begin_output() starts and keep_output_off_tape() keeps).
  Var next_frame(const ModelConfig& c, Var x, Var out, Var x0);
  void begin_output(const ModelConfig& c, Var x0);
  void keep_output_off_tape();
  /// This step's noise input, (B, noise_dim) standard normal, a constant; undefined when
  /// noise_dim is 0.
  Var step_noise(Index rows);

 private:
  /// The head's output as a velocity: itself, or its combination of the velocity modes.
  Var velocity_from_head(const ModelConfig& c, Var out);
  /// The pose + expression state of the frame fed to step(): G's own state when x is the frame
  /// it decoded last, else (teacher forcing: a real frame) the state fitted to x, a constant.
  Var pose_state_of(Var x);
  /// The state with the soft bound applied (ModelConfig::expression_bound): b tanh(c / b) of the
  /// expression coefficients, and of the log-scale and rotation about the reference's in their
  /// within-track spreads; translation unchanged.
  Var within_bound(Var state) const;
  /// The frame of a state: within_bound(state) decoded, or with ModelConfig::bounded_state the
  /// state itself, which next_frame() has already bounded.
  Var decode(Var state) const;

  ad::Parameter velocity_basis_;    // (136, K), a constant of the model: it never gets a gradient
  ad::Parameter mean_shape_;        // (1, 136) pose + expression space: the train mean shape
  ad::Parameter expression_basis_;  // (136, K) likewise constants
  ad::Parameter pose_spread_;       // (1, 2) likewise
  ad::Parameter step_spread_;       // (1, 4 + K) likewise, with scaled_steps
  ad::Parameter expression_share_;  // (1, K) likewise, with expected_shape_reversion
  ad::Parameter expression_range_;  // (2, K) likewise, with expression_range
  // Pose + expression state (B, 4 + K), its start p_0, the state mean reversion pulls towards
  // (p_0, or with expected_shape_reversion p_0 without the estimated momentary expression), the
  // references' aligned shapes (B, 136) and the last decoded frame; on the tape, or as values
  // after keep_output_off_tape().
  Var state_p_, start_p_, target_p_, reference_shape_, last_frame_;
  Mat kept_p_, kept_start_p_, kept_target_p_, kept_reference_shape_, kept_last_frame_;
  bool output_kept_ = false;
  // With ModelConfig::expression_range or reversion_room: the room (B, K) each reference of the
  // rollout has for its expression coefficients on the side of their increase and of their
  // decrease, set by begin_output() (they depend on the references only).
  Mat room_high_, room_low_;
  bool reversion_room_ = false;  // ModelConfig::reversion_room
  bool return_room_ = false;     // ModelConfig::return_room
  bool sided_room() const { return expression_range_.defined() || reversion_room_; }
  Index noise_dim_ = 0;  // ModelConfig::noise_dim
  nn::Rng noise_{1};
  Index noise_first_ = 0, noise_total_ = 0;  // seed_step_noise()
  Real expression_bound_ = 0;  // ModelConfig::expression_bound
  bool bounded_state_ = false;  // ModelConfig::bounded_state
};

/// LSTM generator. Input [x, v, batch-pool(h_prev)] (delta: [x - x0, x0, pool]; with noise_dim
/// also a fresh noise vector); learned initial state MLP([x0, v0]) -> [h0 | c0]; head MLP([h, x,
/// v]) -> velocity (delta: offset).
/// With ModelConfig::anchor_input, x - x0 joins both the LSTM input and the head input.
class RnnGenerator final : public Generator {
 public:
  RnnGenerator(const ModelConfig& config, nn::Rng& rng);
  void begin(Var x0, Var v0) override;
  Var step(Var x, Var v) override;
  void keep_state_off_tape() override;
  void detach_history() override {}  // NoGrad nodes on the tape are already constants
  ad::ParamStore& params() override { return store_; }

 private:
  ModelConfig config_;
  ad::ParamStore store_;
  nn::MLP init_;
  nn::LSTM lstm_;
  nn::MLP head_;
  Var state_, x0_;
  Mat kept_state_, kept_x0_;
  bool state_kept_ = false;
  std::vector<Var> frame_, input_;  // per-step input lists, reused (no allocation per step)
};

/// Transformer generator: embedding of [x, s v] (s = ModelConfig::velocity_scale; with the
/// anchor also x - x0; with noise_dim a fresh noise vector), causal self-attention, batch-cross
/// attention to the partner (keys from the partner's post-self-attention states), feed-forward,
/// post-LayerNorm, no positional encoding; head MLP on [y, x, s v] (head_skip; else y) ->
/// velocity. Decoding uses key/value memories: on the tape for training (differentiable), KV
/// caches for generation; with an attention window both hold the last attention_window steps, so
/// a frame costs O(window).
class TransformerGenerator final : public Generator {
 public:
  TransformerGenerator(const ModelConfig& config, nn::Rng& rng);
  void begin(Var x0, Var v0) override;
  Var step(Var x, Var v) override;
  void keep_state_off_tape() override;    // the caches already live off the tape; x0 is copied
  void detach_history() override;        // moves the KV caches into the tape memories
  ad::ParamStore& params() override { return store_; }

 private:
  struct Memory {  // keys/values of past steps of one attention layer
    std::vector<Var> keys, values;  // training: per-step (B,d) tape nodes
    std::vector<Var> window_keys, window_values;  // the last attention_window of them
    nn::KVCache cache;              // generation
  };
  Var attend(nn::Attention& att, Var query_from, Var keys_from, Memory& memory);

  ModelConfig config_;
  Real velocity_input_scale_;  // ModelConfig::velocity_scale: velocities are ~30x smaller than positions
  ad::ParamStore store_;
  nn::Linear embed_;
  nn::Attention self_att_, cross_att_;
  nn::LayerNorm ln_self_, ln_cross_, ln_ff_;
  nn::MLP ff_;
  nn::MLP head_;
  Memory self_memory_, cross_memory_;
  Var x0_;  // the first frame (anchor input)
  Mat kept_x0_;
  bool x0_kept_ = false;
  std::vector<Var> frame_;  // per-step input list, reused
};

std::unique_ptr<Generator> make_generator(const ModelConfig& config, nn::Rng& rng);

/// Runs G over `observed` real frames (positions, (B,136) each; velocity of frame 0 is `v0`),
/// teacher-forced, then `burn_in` frames generated under NoGrad, then `horizon` generated frames
/// (with gradients when the tape records them). Returns every position from frame 0 on:
/// observed.size() + burn_in + horizon entries, the first observed.size() being the real frames;
/// the predictions of observed frames 1.. (the reconstruction) are returned separately.
///
/// The burn-in (a training option, not in the paper) lets the discriminators judge frames far
/// from the reference, which is where an autoregressive G drifts at generation time, at the cost
/// of a forward pass only: back-propagation is truncated at the burn-in's end.
struct Rollout {
  std::vector<Var> positions;       // frames 0 .. obs+horizon-1 (observed frames are the real ones)
  std::vector<Var> reconstruction;  // G's predictions of observed frames 1 .. obs-1
};
Rollout rollout(Generator& g, const std::vector<Var>& observed, Var v0, int horizon, int burn_in = 0);

}  // namespace models
SUHMO_END
