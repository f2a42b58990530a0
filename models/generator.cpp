#include "models/generator.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>

#include "autograd/ops.hpp"
#include "models/actor.hpp"
#include "models/hitdvae.hpp"
#include "models/shape_model.hpp"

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

constexpr Index kPoseDim = 4;  // [log-scale, angle, t_x, t_y]
bool pose_expression(const ModelConfig& c) { return c.output_space == OutputSpace::PoseExpression; }

/// Output width of the head: 136, the number of velocity modes, or the pose + expression step.
Index head_outputs(const ModelConfig& c) {
  if (pose_expression(c)) return kPoseDim + c.expression_modes;
  return c.velocity_modes > 0 ? c.velocity_modes : kFrameDim;
}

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
      lstm_(store_, "lstm", frame_inputs(c) + c.noise_dim + (c.pair_g ? c.hidden : 0), c.hidden, rng),
      head_(store_, "head", {c.hidden + frame_inputs(c), c.hidden, c.hidden, head_outputs(c)}, rng, head_options(c, Real(0.01))) {
  start_quiet(head_);
  add_constants(store_, c);
}

void RnnGenerator::begin(Var x0, Var v0) {
  state_kept_ = false;
  x0_ = x0;
  begin_output(config_, x0);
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
  if (config_.noise_dim > 0) input_.push_back(step_noise(x.rows()));
  if (config_.pair_g) input_.push_back(ad::pair_max(nn::lstm_hidden(state_)));
  state_ = lstm_.step(ad::concat_cols(input_), state_);
  frame_.insert(frame_.begin(), nn::lstm_hidden(state_));
  Var out = head_(ad::concat_cols(frame_));
  return config_.delta ? ad::add(x0_, out) : next_frame(config_, x, out, x0_);
}

void RnnGenerator::keep_state_off_tape() {
  kept_state_ = state_.val();
  kept_x0_ = x0_.val();
  state_kept_ = true;
  keep_output_off_tape();
}

// ---------------------------------------------------------------------------------------------
// Transformer
// ---------------------------------------------------------------------------------------------
TransformerGenerator::TransformerGenerator(const ModelConfig& c, nn::Rng& rng)
    : config_(c),
      velocity_input_scale_(static_cast<Real>(c.velocity_scale > 0 ? c.velocity_scale : 1.0)),
      embed_(store_, "embed", frame_inputs(c) + c.noise_dim, c.embed, rng),
      self_att_(store_, "self_attention", c.embed, rng),
      cross_att_(store_, "cross_attention", c.embed, rng),
      ln_self_(store_, "ln_self", c.embed),
      ln_cross_(store_, "ln_cross", c.embed),
      ln_ff_(store_, "ln_ff", c.embed),
      ff_(store_, "ff", {c.embed, c.hidden, c.embed}, rng, {false, Real(0.2), nn::Init::TorchDefault, false}),
      head_(store_, "head", {c.embed + (c.head_skip ? frame_inputs(c) : 0), c.hidden, head_outputs(c)}, rng,
            {true, Real(0.2), nn::Init::TorchDefault, false}) {
  start_quiet(head_);
  add_constants(store_, c);
}

void TransformerGenerator::begin(Var x0, Var) {
  x0_ = x0;
  x0_kept_ = false;
  begin_output(config_, x0);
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
  keep_output_off_tape();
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
  // The noise is the embedding's input only: the head's skip input stays [x, s v (, x - x0)].
  if (config_.noise_dim > 0) frame_.push_back(step_noise(x.rows()));
  Var z = embed_(ad::concat_cols(frame_));
  if (config_.noise_dim > 0) frame_.pop_back();
  Var s = ln_self_(ad::add(z, attend(self_att_, z, z, self_memory_)));
  if (config_.pair_g) s = ln_cross_(ad::add(s, attend(cross_att_, s, ad::pair_swap(s), cross_memory_)));
  Var y = ln_ff_(ad::add(s, ff_(s)));
  if (!config_.head_skip) return next_frame(config_, x, head_(y), x0_);
  frame_.insert(frame_.begin(), y);  // [y, x, s v (, x - x0)], as the RNN head's [h, x, v]
  return next_frame(config_, x, head_(ad::concat_cols(frame_)), x0_);
}

void Generator::set_velocity_basis(const Mat& basis) {
  ad::check_shape(velocity_basis_.defined() && basis.rows() == velocity_basis_.rows() && basis.cols() == velocity_basis_.cols(),
                  "set_velocity_basis", "needs a (136, velocity_modes) basis and a generator with velocity modes");
  velocity_basis_.value() = basis;
}

void Generator::add_constants(ad::ParamStore& store, const ModelConfig& c) {
  if (c.velocity_modes > 0) velocity_basis_ = store.add("velocity_basis", kFrameDim, c.velocity_modes);
  if (pose_expression(c)) {
    mean_shape_ = store.add("mean_shape", 1, kFrameDim);
    expression_basis_ = store.add("expression_basis", kFrameDim, c.expression_modes);
    pose_spread_ = store.add("pose_spread", 1, 2);
    if (c.scaled_steps) step_spread_ = store.add("step_spread", 1, kPoseDim + c.expression_modes);
    if (c.expected_shape_reversion) expression_share_ = store.add("expression_share", 1, c.expression_modes);
    if (c.expression_range > 0) expression_range_ = store.add("expression_range", 2, c.expression_modes);
    expression_bound_ = static_cast<Real>(c.expression_bound);
    bounded_state_ = c.bounded_state;
    reversion_room_ = c.reversion_room;
    return_room_ = c.return_room;
  }
  noise_dim_ = c.noise_dim;
}

void Generator::seed_step_noise(std::uint64_t seed, Index first, Index total) {
  ad::check_shape(first >= 0 && total >= 0 && (total == 0 || first < total), "seed_step_noise",
                  "needs 0 <= first < total (or total 0 for the rollout's own rows)");
  noise_.seed(seed);
  noise_first_ = first;
  noise_total_ = total;
}

Var Generator::step_noise(Index rows) {
  if (noise_dim_ == 0) return Var();
  const Index total = noise_total_ > 0 ? noise_total_ : rows;
  ad::check_shape(noise_first_ + rows <= total, "Generator", "the batch share is outside the noise rows (seed_step_noise)");
  MatMap z = ad::tape().new_value(rows, noise_dim_);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (Index r = 0; r < total; ++r)  // every row is drawn, so each share sees its own rows of one draw
    for (Index j = 0; j < noise_dim_; ++j) {
      const double value = normal(noise_);
      if (r >= noise_first_ && r < noise_first_ + rows) z(r - noise_first_, j) = static_cast<Real>(value);
    }
  return ad::tape().constant(z);
}

void Generator::set_shape_model(const Mat& mean_shape, const Mat& basis, const Mat& pose_spread) {
  ad::check_shape(mean_shape_.defined() && mean_shape.rows() == 1 && mean_shape.cols() == kFrameDim &&
                      basis.rows() == kFrameDim && basis.cols() == expression_basis_.cols() && pose_spread.rows() == 1 &&
                      pose_spread.cols() == 2 && pose_spread.minCoeff() > 0,
                  "set_shape_model",
                  "needs a (1,136) mean shape, a (136, expression_modes) basis, a positive (1,2) pose spread and a pose + expression generator");
  mean_shape_.value() = mean_shape;
  expression_basis_.value() = basis;
  pose_spread_.value() = pose_spread;
}

void Generator::set_step_spread(const Mat& step_spread) {
  ad::check_shape(step_spread_.defined() && step_spread.rows() == 1 && step_spread.cols() == step_spread_.cols() &&
                      step_spread.minCoeff() > 0,
                  "set_step_spread", "needs a positive (1, 4 + expression_modes) spread and a generator with scaled_steps");
  step_spread_.value() = step_spread;
}

void Generator::set_expression_share(const Mat& share) {
  ad::check_shape(expression_share_.defined() && share.rows() == 1 && share.cols() == expression_share_.cols() &&
                      share.minCoeff() > 0 && share.maxCoeff() <= 1,
                  "set_expression_share",
                  "needs a (1, expression_modes) share in (0, 1] and a generator with expected_shape_reversion");
  expression_share_.value() = share;
}

void Generator::set_expression_range(const Mat& range) {
  ad::check_shape(expression_range_.defined() && range.rows() == 2 && range.cols() == expression_range_.cols() &&
                      (range.row(0).array() < range.row(1).array()).all(),
                  "set_expression_range",
                  "needs a (2, expression_modes) range with row 0 below row 1 and a generator with expression_range");
  expression_range_.value() = range;
}

namespace {
/// The decoder's soft bound: y = a tanh(x / a) elementwise (a > 0), and its inverse for fitted states.
Var soft_bound(Var x, Real a) { return ad::scale(ad::tanh(ad::scale(x, Real(1) / a)), a); }
double unbound(double y, double a) { return a * std::atanh(std::clamp(y / a, -0.999, 0.999)); }
}  // namespace

void Generator::begin_output(const ModelConfig& c, Var x0) {
  output_kept_ = false;
  if (!pose_expression(c)) return;
  const Eigen::RowVectorXd mean = mean_shape_.value().cast<double>();
  ad::check_shape(mean.squaredNorm() > 0, "Generator", "the pose + expression space needs a shape model (set_shape_model)");
  const Index B = x0.rows(), K = expression_basis_.cols();
  MatMap p = ad::tape().new_value(B, kPoseDim + K), shapes = ad::tape().new_value(B, kFrameDim);
  p.setZero();
  for (Index b = 0; b < B; ++b) {
    const Eigen::RowVectorXd frame = x0.val().row(b).cast<double>();
    const ShapePose pose = pose_of(frame, mean);
    shapes.row(b) = shape_in_pose_frame(frame, pose).cast<Real>();
    p.row(b).head(kPoseDim) << Real(pose.log_scale), Real(pose.angle), Real(pose.tx), Real(pose.ty);
  }
  start_p_ = state_p_ = ad::tape().constant(p);
  reference_shape_ = ad::tape().constant(shapes);
  target_p_ = start_p_;
  if (expression_share_.defined()) {
    // The reference's coefficients against the mean shape, their expected momentary part, and
    // the state of the reference without it (within the bound, so that the target decodes).
    const Eigen::MatrixXd basis = expression_basis_.value().cast<double>();
    const Eigen::RowVectorXd share = expression_share_.value().cast<double>();
    // With the reversion room, the target keeps its distance and the room on its side grows by
    // it (ModelConfig::reversion_room); without, it is clamped inside the symmetric bound.
    const auto bound = static_cast<double>(expression_bound_);
    MatMap target = ad::tape().new_value(B, kPoseDim + K);
    target = p;
    if (reversion_room_) {
      room_high_.resize(B, K);
      room_low_.resize(B, K);
    }
    for (Index b = 0; b < B; ++b) {
      const Eigen::RowVectorXd coefficients = expression_coefficients(shapes.row(b).cast<double>() - mean, basis);
      for (Index k = 0; k < K; ++k) {
        double moved = -share[k] * coefficients[k];
        if (reversion_room_) {
          // The target lies between the reference and the mean shape, so either room holds it.
          const double widened = return_room_ ? -coefficients[k] : moved;
          room_high_(b, k) = Real(bound + std::max(widened, 0.0));
          room_low_(b, k) = Real(bound + std::max(-widened, 0.0));
        } else {
          if (bound > 0) moved = std::clamp(moved, -0.9 * bound, 0.9 * bound);
          if (bound > 0 && !bounded_state_) moved = unbound(moved, bound);
        }
        target(b, kPoseDim + k) = Real(moved);
      }
    }
    target_p_ = ad::tape().constant(target);
  } else if (expression_range_.defined()) {
    // Each reference's room on either side: the distance to the data's range's end, a fifth of
    // the bound at least (so a reference beyond the range still moves a little outwards and its
    // state never sits at the bound, where the gradient vanishes) and the bound at most. A
    // reference beyond the range in some direction (a shape no training frame has) is pulled back
    // to the range's end there; one inside it is its own target, as without a range.
    const Eigen::MatrixXd basis = expression_basis_.value().cast<double>();
    const Eigen::MatrixXd range = expression_range_.value().cast<double>();
    const auto bound = static_cast<double>(expression_bound_);
    room_high_.resize(B, K);
    room_low_.resize(B, K);
    MatMap target = ad::tape().new_value(B, kPoseDim + K);
    target = p;
    for (Index b = 0; b < B; ++b) {
      const Eigen::RowVectorXd g = expression_coefficients(shapes.row(b).cast<double>() - mean, basis);
      for (Index k = 0; k < K; ++k) {
        const double high = std::clamp(range(1, k) - g[k], 0.2 * bound, bound);
        const double low = std::clamp(g[k] - range(0, k), 0.2 * bound, bound);
        room_high_(b, k) = Real(high);
        room_low_(b, k) = Real(low);
        const double back = std::clamp(g[k], range(0, k), range(1, k)) - g[k];
        target(b, kPoseDim + k) = Real(std::clamp(back, -0.9 * low, 0.9 * high));
      }
    }
    target_p_ = ad::tape().constant(target);
  }
  last_frame_ = x0;  // p_0 decodes to x0 (up to rounding): frame 0 continues from p_0
}

void Generator::keep_output_off_tape() {
  if (!state_p_.defined()) return;
  kept_p_ = state_p_.val();
  kept_start_p_ = start_p_.val();
  kept_target_p_ = target_p_.val();
  kept_reference_shape_ = reference_shape_.val();
  kept_last_frame_ = last_frame_.val();
  output_kept_ = true;
}

Var Generator::pose_state_of(Var x) {
  if (output_kept_) {
    state_p_ = ad::tape().constant(kept_p_);
    start_p_ = ad::tape().constant(kept_start_p_);
    target_p_ = ad::tape().constant(kept_target_p_);
    reference_shape_ = ad::tape().constant(kept_reference_shape_);
    last_frame_ = ad::tape().constant(kept_last_frame_);
    output_kept_ = false;
  }
  if (x.rows() == last_frame_.rows() && (x.val().array() == last_frame_.val().array()).all()) return state_p_;
  // A frame G did not decode (a teacher-forced real one): its state is fitted, as data.
  const Index B = x.rows(), K = expression_basis_.cols();
  const Eigen::MatrixXd basis = expression_basis_.value().cast<double>();
  const auto bound = static_cast<double>(expression_bound_);
  MatMap p = ad::tape().new_value(B, kPoseDim + K);
  for (Index b = 0; b < B; ++b) {
    const PoseExpression f = fit_pose_expression(x.val().row(b).cast<double>(), reference_shape_.val().row(b).cast<double>(), basis);
    // The fit gives decoded values. An unbounded state is their inverse image under the decoder's
    // bound (decode()); a bounded state is the decoded values themselves, kept inside the bound.
    const auto inside = [&](double y, double a) {
      if (a <= 0) return y;
      return bounded_state_ ? std::clamp(y, -0.999 * a, 0.999 * a) : unbound(y, a);
    };
    const double s0 = start_p_.val()(b, 0), a0 = start_p_.val()(b, 1);
    const double scale = s0 + inside(f.pose.log_scale - s0, bound * pose_spread_.value()(0, 0));
    const double angle = a0 + inside(f.pose.angle - a0, bound * pose_spread_.value()(0, 1));
    p.row(b).head(kPoseDim) << Real(scale), Real(angle), Real(f.pose.tx), Real(f.pose.ty);
    for (Index k = 0; k < K; ++k) p(b, kPoseDim + k) = Real(inside(f.coefficients[k], bound));
  }
  if (sided_room()) {
    // bounded_state is on (ModelConfig::expression_range and reversion_room need it): the fitted
    // coefficients are kept inside each side's room.
    for (Index b = 0; b < B; ++b)
      for (Index k = 0; k < K; ++k)
        p(b, kPoseDim + k) = std::clamp(p(b, kPoseDim + k), Real(-0.999) * room_low_(b, k), Real(0.999) * room_high_(b, k));
  }
  return ad::tape().constant(p);
}

Var Generator::within_bound(Var p) const {
  const Index K = expression_basis_.cols();
  // Expression in units of its spread; scale and rotation within the same number of their
  // within-track spreads of the reference's own (translation is left free).
  std::vector<Var> parts;
  for (Index j = 0; j < 2; ++j) {
    Var start = ad::slice_cols(start_p_, j, 1);
    Var deviation = ad::sub(ad::slice_cols(p, j, 1), start);
    parts.push_back(ad::add(start, soft_bound(deviation, expression_bound_ * pose_spread_.value()(0, j))));
  }
  parts.push_back(ad::slice_cols(p, 2, 2));
  Var coefficients = ad::slice_cols(p, kPoseDim, K);
  if (!sided_room()) {
    parts.push_back(soft_bound(coefficients, expression_bound_));
    return ad::concat_cols(parts);
  }
  // a tanh(c / a) with the room a on the side of c's sign: continuous with slope 1 at c = 0, where
  // the two sides meet; the side is chosen from the value, so a is a constant of the step.
  const Mat room = (coefficients.val().array() >= Real(0)).select(room_high_.array(), room_low_.array()).matrix();
  const Mat inverse = room.cwiseInverse();
  Var a = ad::tape().constant(room);
  parts.push_back(ad::mul(a, ad::tanh(ad::mul(coefficients, ad::tape().constant(inverse)))));
  return ad::concat_cols(parts);
}

Var Generator::decode(Var p) const {
  const Index K = expression_basis_.cols();
  if (expression_bound_ > 0 && !bounded_state_) p = within_bound(p);
  Var pose = ad::slice_cols(p, 0, kPoseDim);
  Var coefficients = ad::slice_cols(p, kPoseDim, K);
  // A constant copy: the basis is data, not a weight, so it must not receive a gradient.
  Var shape = ad::add(reference_shape_, ad::matmul_nt(coefficients, ad::tape().constant(expression_basis_.value())));
  return ad::similarity_transform(shape, pose);
}

Var Generator::next_frame(const ModelConfig& c, Var x, Var out, Var x0) {
  if (!pose_expression(c)) return integrate(c, x, velocity_from_head(c, out), x0);
  Var previous = pose_state_of(x);
  // A constant copy, as the basis: the spread is data, not a weight.
  if (c.scaled_steps) out = ad::mul_rowvec(out, ad::tape().constant(step_spread_.value()));
  Var p = ad::add(previous, out);
  if (c.mean_reversion > 0) p = ad::sub(p, ad::scale(ad::sub(previous, target_p_), static_cast<Real>(c.mean_reversion)));
  if (bounded_state_ && expression_bound_ > 0) p = within_bound(p);
  state_p_ = p;
  last_frame_ = decode(p);
  return last_frame_;
}

Var Generator::velocity_from_head(const ModelConfig& c, Var out) {
  if (c.velocity_modes == 0) return out;
  // A constant copy: the basis is data, not a weight, so it must not receive a gradient.
  return ad::matmul_nt(out, ad::tape().constant(velocity_basis_.value()));
}

std::unique_ptr<Generator> make_generator(const ModelConfig& config, nn::Rng& rng) {
  switch (config.variant) {
    case Variant::Rnn: return std::make_unique<RnnGenerator>(config, rng);
    case Variant::Transformer: return std::make_unique<TransformerGenerator>(config, rng);
    case Variant::Actor: return std::make_unique<ActorGenerator>(config, rng);
    case Variant::HitDvae: return std::make_unique<HitDvaeGenerator>(config, rng);
  }
  throw std::logic_error("make_generator: unknown variant");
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
