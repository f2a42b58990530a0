#include "models/generator.hpp"

#include <optional>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace models {

namespace {
nn::MLPOptions head_options(const ModelConfig& c, Real slope) {
  // The authors' G head: Linear -> LayerNorm -> LeakyReLU per hidden layer, Kaiming-normal init.
  return {true, slope, nn::Init::KaimingNormal, c.spectral_norm_g};
}

/// Scales the head's output layer down so an untrained G starts almost still: with unit-scale
/// LayerNorm features, a default-initialised output layer predicts velocities of order 1 (the
/// face's size) per frame, and the first steps of training are spent undoing an explosion.
void start_quiet(nn::MLP& head) {
  head.linears().back().weight().value() *= Real(0.01);
  head.linears().back().bias().value().setZero();
}

bool uses_anchor(const ModelConfig& c) { return c.anchor_input && !c.delta; }
/// Width of the per-frame input: [x, v] (delta: [x - x0, x0]), plus x - x0 with the anchor.
Index frame_inputs(const ModelConfig& c) { return (uses_anchor(c) ? 3 : 2) * kFrameDim; }

/// Output width of a velocity head: 136, or the number of velocity modes.
Index head_outputs(const ModelConfig& c) { return c.velocity_modes > 0 ? c.velocity_modes : kFrameDim; }

/// x + velocity, pulled back towards x0 by ModelConfig::mean_reversion.
Var integrate(const ModelConfig& c, Var x, Var velocity, Var x0) {
  Var next = ad::add(x, velocity);
  if (c.mean_reversion > 0) next = ad::sub(next, ad::scale(ad::sub(x, x0), static_cast<Real>(c.mean_reversion)));
  return next;
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// RNN
// ---------------------------------------------------------------------------------------------
RnnGenerator::RnnGenerator(const ModelConfig& c, nn::Rng& rng)
    : config_(c),
      init_(store_, "init", {2 * kFrameDim, 2 * c.hidden, 2 * c.hidden}, rng, {false, 0, nn::Init::TorchDefault, false}),
      lstm_(store_, "lstm", frame_inputs(c) + (c.pair_g ? c.hidden : 0), c.hidden, rng),
      head_(store_, "head", {c.hidden + frame_inputs(c), c.hidden, c.hidden, head_outputs(c)}, rng, head_options(c, Real(0.01))) {
  start_quiet(head_);
  if (c.velocity_modes > 0) velocity_basis_ = store_.add("velocity_basis", kFrameDim, c.velocity_modes);
}

void RnnGenerator::begin(Var x0, Var v0) {
  state_kept_ = false;
  x0_ = x0;
  if (config_.learned_init) {
    // The authors' MLP_init is Linear -> ReLU -> Linear; LeakyReLU with slope 0 is exactly ReLU.
    state_ = init_(ad::concat_cols({x0, v0}));
  } else {
    state_ = lstm_.zero_state(x0.rows());
  }
}

Var RnnGenerator::step(Var x, Var v) {
  if (state_kept_) {
    state_ = ad::tape().constant(kept_state_);
    x0_ = ad::tape().constant(kept_x0_);
    state_kept_ = false;
  }
  Var a = config_.delta ? ad::sub(x, x0_) : x;
  Var b = config_.delta ? x0_ : v;
  frame_.assign({a, b});
  if (uses_anchor(config_)) frame_.push_back(ad::sub(x, x0_));
  input_ = frame_;
  if (config_.pair_g) input_.push_back(ad::pair_max(nn::lstm_hidden(state_)));
  state_ = lstm_.step(ad::concat_cols(input_), state_);
  frame_.insert(frame_.begin(), nn::lstm_hidden(state_));
  Var out = head_(ad::concat_cols(frame_));
  return config_.delta ? ad::add(x0_, out) : integrate(config_, x, velocity_from_head(config_, out), x0_);
}

void RnnGenerator::keep_state_off_tape() {
  kept_state_ = state_.val();
  kept_x0_ = x0_.val();
  state_kept_ = true;
}

// ---------------------------------------------------------------------------------------------
// Transformer
// ---------------------------------------------------------------------------------------------
TransformerGenerator::TransformerGenerator(const ModelConfig& c, nn::Rng& rng)
    : config_(c),
      velocity_input_scale_(static_cast<Real>(c.velocity_scale > 0 ? c.velocity_scale : 1.0)),
      embed_(store_, "embed", frame_inputs(c), c.embed, rng),
      self_att_(store_, "self_attention", c.embed, rng),
      cross_att_(store_, "cross_attention", c.embed, rng),
      ln_self_(store_, "ln_self", c.embed),
      ln_cross_(store_, "ln_cross", c.embed),
      ln_ff_(store_, "ln_ff", c.embed),
      ff_(store_, "ff", {c.embed, c.hidden, c.embed}, rng, {false, Real(0.2), nn::Init::TorchDefault, false}),
      head_(store_, "head", {c.embed + (c.head_skip ? frame_inputs(c) : 0), c.hidden, head_outputs(c)}, rng,
            {true, Real(0.2), nn::Init::TorchDefault, false}) {
  start_quiet(head_);
  if (c.velocity_modes > 0) velocity_basis_ = store_.add("velocity_basis", kFrameDim, c.velocity_modes);
}

void TransformerGenerator::begin(Var x0, Var) {
  x0_ = x0;
  x0_kept_ = false;
  for (Memory* m : {&self_memory_, &cross_memory_}) {
    m->keys.clear();
    m->values.clear();
    m->cache.reset(x0.rows(), config_.embed, 64, config_.attention_window);
  }
}

Var TransformerGenerator::attend(nn::Attention& att, Var query_from, Var keys_from, Memory& memory) {
  if (!ad::tape().grad_enabled()) return att.decode(query_from, keys_from, memory.cache);
  // Training: this step's projected key and value join the memory on the tape, and the query
  // attends to all of them (every stored step is in the past, so no mask is needed).
  // With an attention window only the last attention_window steps take part, as in decode().
  const Index B = query_from.rows();
  memory.keys.push_back(att.key(keys_from));
  memory.values.push_back(att.value(keys_from));
  const Index held = static_cast<Index>(memory.keys.size());
  const Index t = config_.attention_window > 0 ? std::min<Index>(held, config_.attention_window) : held;
  memory.window_keys.assign(memory.keys.end() - t, memory.keys.end());  // reuses its capacity
  memory.window_values.assign(memory.values.end() - t, memory.values.end());
  Index* index = ad::tape().scratch_array<Index>(static_cast<std::size_t>(t * B));
  for (Index b = 0; b < B; ++b)
    for (Index s = 0; s < t; ++s) index[b * t + s] = s * B + b;  // time-major -> batch-major
  Var k = ad::gather_rows(ad::concat_rows(memory.window_keys), index, t * B);
  Var v = ad::gather_rows(ad::concat_rows(memory.window_values), index, t * B);
  return att.attend_projected(att.query(query_from), k, v, B, /*causal=*/false);
}

void TransformerGenerator::keep_state_off_tape() {
  kept_x0_ = x0_.val();
  x0_kept_ = true;
}

void TransformerGenerator::detach_history() {
  if (!ad::tape().grad_enabled()) return;  // still generating: the caches go on serving decode()
  for (Memory* m : {&self_memory_, &cross_memory_}) {
    const Index B = m->cache.batch(), T = m->cache.length(), d = config_.embed;
    for (Index s = 0; s < T; ++s) {  // oldest first, as attend() appends them
      MatMap k = ad::tape().new_value(B, d), v = ad::tape().new_value(B, d);
      for (Index b = 0; b < B; ++b) {
        k.row(b) = m->cache.keys(b).row(m->cache.slot(s));
        v.row(b) = m->cache.values(b).row(m->cache.slot(s));
      }
      m->keys.push_back(ad::tape().constant(k));
      m->values.push_back(ad::tape().constant(v));
    }
    m->cache.reset(B, d, 64, config_.attention_window);
  }
}

Var TransformerGenerator::step(Var x, Var v) {
  if (x0_kept_) {
    x0_ = ad::tape().constant(kept_x0_);
    x0_kept_ = false;
  }
  // Velocities are scaled up to the positions' range before the embedding (the discriminators'
  // input scaling): unscaled, the embedding barely sees them and G learns to stand still.
  frame_.assign({x, ad::scale(v, velocity_input_scale_)});
  if (uses_anchor(config_)) frame_.push_back(ad::sub(x, x0_));
  Var z = embed_(ad::concat_cols(frame_));
  Var s = ln_self_(ad::add(z, attend(self_att_, z, z, self_memory_)));
  if (config_.pair_g) s = ln_cross_(ad::add(s, attend(cross_att_, s, ad::pair_swap(s), cross_memory_)));
  Var y = ln_ff_(ad::add(s, ff_(s)));
  if (!config_.head_skip) return integrate(config_, x, velocity_from_head(config_, head_(y)), x0_);
  frame_.insert(frame_.begin(), y);  // [y, x, s v (, x - x0)], as the RNN head's [h, x, v]
  return integrate(config_, x, velocity_from_head(config_, head_(ad::concat_cols(frame_))), x0_);
}

void Generator::set_velocity_basis(const Mat& basis) {
  ad::check_shape(velocity_basis_.defined() && basis.rows() == velocity_basis_.rows() && basis.cols() == velocity_basis_.cols(),
                  "set_velocity_basis", "needs a (136, velocity_modes) basis and a generator with velocity modes");
  velocity_basis_.value() = basis;
}

Var Generator::velocity_from_head(const ModelConfig& c, Var out) {
  if (c.velocity_modes == 0) return out;
  // A constant copy: the basis is data, not a weight, so it must not receive a gradient.
  return ad::matmul_nt(out, ad::tape().constant(velocity_basis_.value()));
}

std::unique_ptr<Generator> make_generator(const ModelConfig& config, nn::Rng& rng) {
  if (config.variant == Variant::Rnn) return std::make_unique<RnnGenerator>(config, rng);
  return std::make_unique<TransformerGenerator>(config, rng);
}

Rollout rollout(Generator& g, const std::vector<Var>& observed, Var v0, int horizon, int burn_in) {
  ad::check_shape(!observed.empty(), "rollout", "needs at least one observed frame");
  ad::check_shape(horizon >= 0 && burn_in >= 0, "rollout", "needs horizon >= 0 and burn_in >= 0");
  Rollout r;
  r.positions = observed;
  g.begin(observed[0], v0);
  Var x = observed[0], v = v0;
  const std::size_t burn_end = observed.size() + static_cast<std::size_t>(burn_in);  // first frame with gradients
  const std::size_t total = burn_end + static_cast<std::size_t>(horizon);
  for (std::size_t t = 0; t + 1 < total; ++t) {
    if (burn_in > 0 && t + 1 == burn_end) g.detach_history();
    // With a burn-in the observed frames run under NoGrad too, so that the whole past is in one
    // form (the Transformer's KV caches) when detach_history() hands it to the tape.
    std::optional<ad::NoGrad> burning;
    if (burn_in > 0 && t + 1 < burn_end) burning.emplace();
    Var next = g.step(x, v);
    if (t + 1 < observed.size()) {
      r.reconstruction.push_back(next);
      v = ad::sub(observed[t + 1], observed[t]);  // teacher forcing: the real next frame
      x = observed[t + 1];
    } else {
      v = ad::sub(next, x);
      x = next;
      r.positions.push_back(next);
    }
  }
  return r;
}

}  // namespace models
SUHMO_END
