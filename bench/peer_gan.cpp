#include "bench/peer_gan.hpp"

#include <optional>

#include "autograd/gemm.hpp"
#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace bench {

namespace {
nn::MLPOptions leaky02() { return {false, Real(0.2), nn::Init::TorchDefault, false}; }

// Parameters only, in order, without the store's alignment padding (which differs between the
// float32 and float64 builds: every parameter starts on a 64-byte boundary).
std::vector<double> flatten(const ad::ParamStore& s, const Real* array) {
  std::vector<double> out;
  for (const ad::ParamInfo& p : s.params()) out.insert(out.end(), array + p.offset, array + p.offset + p.rows * p.cols);
  return out;
}
}  // namespace

double iteration_gemm_flops(const PeerConfig& c, const IterWindows& w) {
  const double H = static_cast<double>(c.hidden), B = static_cast<double>(c.batch), T = static_cast<double>(c.frames);
  const double D = static_cast<double>(kFrame), F = static_cast<double>(kFeature);
  auto mm = [](double m, double n, double k) { return 2.0 * m * n * k; };
  // G, one step forward: input projection, recurrence, head (2 layers).
  const double g_fwd = mm(B, 4 * H, 2 * D + H) + mm(B, 4 * H, H) + mm(B, H, H) + mm(B, D, H);
  // A sequence D over tau steps: projection, recurrence, head.
  auto seq_proj = [&](double tau) { return mm(tau * B, 4 * H, F); };
  auto seq_rec = [&](double tau) { return mm(tau * B, 4 * H, H); };
  // The forward recurrence of a zero initial state skips step 0 (nn::lstm_sequence): tau - 1 products.
  const double head = mm(B, H, H) + mm(B, 1, H);
  const double frame_l1 = mm(T * B, H, F), frame_rest = mm(T * B, H, H) + mm(T * B, 1, H);
  double f = 0;
  // ---- D step: G forward (no grad), D forward on real and fake, D backward (weights; input
  // gradients only inside D, never into the data).
  f += T * g_fwd;
  for (int pass = 0; pass < 2; ++pass) {
    for (const Window& win : w.d) {
      const double tau = static_cast<double>(win.tau);
      f += seq_proj(tau) + seq_rec(tau - 1) + head;                // forward
      f += seq_proj(tau);                                          // dW_ih
      f += seq_rec(tau) + mm((tau - 1) * B, H, 4 * H);             // dW_hh, dh (steps 1..)
      f += 2 * head;                                               // head dW + dX
    }
    f += frame_l1 + frame_rest;            // forward
    f += frame_l1 + 2 * frame_rest;        // dW all layers, dX of layers 2 and 3
  }
  // ---- G step: G forward, D forward on fake, D backward (input gradients only), G backward.
  f += T * g_fwd;
  for (const Window& win : w.g) {
    const double tau = static_cast<double>(win.tau);
    f += seq_proj(tau) + seq_rec(tau - 1) + head;
    f += seq_proj(tau) + mm((tau - 1) * B, H, 4 * H) + head;  // dX of projection, dh, head dX
  }
  f += frame_l1 + frame_rest;
  f += frame_l1 + frame_rest;
  f += 2 * T * g_fwd;  // dW + dX of every G product
  return f;
}

PeerGAN::PeerGAN(const PeerConfig& c)
    : config_(c),
      rng_(c.seed),
      noise_rng_(c.seed + 7),
      window_rng_(c.seed + 1),
      g_cell_(g_store_, "G.cell", 2 * kFrame + c.hidden, c.hidden, rng_),
      g_out_(g_store_, "G.out", {c.hidden, c.hidden, kFrame}, rng_, leaky02()),
      dj_lstm_(d_store_, "Dj.lstm", kFeature, c.hidden, rng_),
      dm_lstm_(d_store_, "Dm.lstm", kFeature, c.hidden, rng_),
      dj_head_(d_store_, "Dj.head", {c.hidden, c.hidden, 1}, rng_, leaky02()),
      dm_head_(d_store_, "Dm.head", {c.hidden, c.hidden, 1}, rng_, leaky02()),
      df_(d_store_, "Df.net", {kFeature, c.hidden, c.hidden, 1}, rng_, leaky02()),
      adam_g_(g_store_, nn::AdamOptions{2e-5, 0.5, 0.999, 1e-8}),
      adam_d_(d_store_, nn::AdamOptions{1e-5, 0.5, 0.999, 1e-8}) {
  ad::check_shape(c.batch >= 2 && c.batch % 2 == 0, "PeerGAN", "the batch must be even (pairs)");
  const Index B = c.batch, T = c.frames;
  // The peer's "real" data: a random walk of landmark positions (B, T+1, 136) plus one offset.
  std::mt19937_64 data_rng(c.seed + 3);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Eigen::RowVectorXd offset(kFrame);
  for (Index j = 0; j < kFrame; ++j) offset[j] = uniform(data_rng);
  real_.resize(T * B, kFrame);
  p0_.resize(B, kFrame);
  v0_.setZero(B, kFrame);
  for (Index b = 0; b < B; ++b) {
    Eigen::RowVectorXd walk = Eigen::RowVectorXd::Zero(kFrame);
    for (Index t = 0; t <= T; ++t) {
      for (Index j = 0; j < kFrame; ++j) walk[j] += 0.01 * normal(data_rng);
      Eigen::RowVectorXd p = walk + offset;
      if (t == 0)
        p0_.row(b) = p.cast<Real>();
      else
        real_.row((t - 1) * B + b) = p.cast<Real>();
    }
  }
  z_.resize(B, 2 * c.hidden);
  fake_.resize(T * B, kFrame);
  parts_.reserve(8);
  steps_.reserve(static_cast<std::size_t>(T));
}

Window PeerGAN::next_window() {
  if (preset_at_ < preset_.size()) return preset_[preset_at_++];
  const Index T = config_.frames;
  Window w;
  w.tau = std::uniform_int_distribution<Index>(kShortestWindow, T)(window_rng_);
  w.start = std::uniform_int_distribution<Index>(0, T - w.tau)(window_rng_);
  return w;
}

Var PeerGAN::generate() {
  const Index B = config_.batch, H = config_.hidden;
  // [h | c] = [z | 0], z = 0.1 N(0, 1), drawn in double so both precisions see the same noise.
  std::normal_distribution<double> normal(0.0, 1.0);
  for (Index b = 0; b < B; ++b)
    for (Index j = 0; j < 2 * H; ++j) z_(b, j) = j < H ? static_cast<Real>(0.1 * normal(noise_rng_)) : Real(0);
  ad::Tape& tp = ad::tape();
  Var state = tp.external(z_.data(), nullptr, B, 2 * H);
  Var p = tp.external(p0_.data(), nullptr, B, kFrame);
  Var v = tp.external(v0_.data(), nullptr, B, kFrame);
  steps_.clear();
  for (Index t = 0; t < config_.frames; ++t) {
    parts_.assign({p, v, ad::pair_max(nn::lstm_hidden(state))});
    state = g_cell_.step(ad::concat_cols(parts_), state);
    v = g_out_(nn::lstm_hidden(state));
    p = ad::add(p, v);
    steps_.push_back(p);
  }
  return ad::concat_rows(steps_);
}

Var PeerGAN::kinematics(Var P) {
  // v_t = p_t - p_{t-1} (v_0 = 0), a_t = v_t - v_{t-1} (a_0 = 0): torch.diff with prepend.
  const Index B = config_.batch, N = P.rows();
  ad::Tape& tp = ad::tape();
  MatMap zeros = tp.new_value(B, kFrame);
  zeros.setZero();
  Var zero = tp.constant(zeros);
  auto diff = [&](Var x) {
    parts_.assign({zero, ad::sub(ad::slice_rows(x, B, N - B), ad::slice_rows(x, 0, N - B))});
    return ad::concat_rows(parts_);
  };
  Var V = diff(P);
  Var A = diff(V);
  parts_.assign({P, V, A});
  return ad::concat_cols(parts_);
}

Var PeerGAN::seq_score(nn::LSTM& lstm, nn::MLP& head, bool joint, Var features, Window w) {
  const Index B = config_.batch;
  Var x = ad::slice_rows(features, w.start * B, w.tau * B);
  Var h = nn::lstm_hidden(lstm.run(x, w.tau, lstm.zero_state(B)));
  if (joint) h = ad::pair_max(h);
  return head(h);
}

PeerGAN::Scores PeerGAN::score(Var features, Window wj, Window wm) {
  Scores s;
  s.joint = seq_score(dj_lstm_, dj_head_, true, features, wj);
  s.marginal = seq_score(dm_lstm_, dm_head_, false, features, wm);
  s.frame = df_(features);
  return s;
}

double PeerGAN::d_step(Window wj, Window wm) {
  ad::Tape& tp = ad::tape();
  tp.clear();
  d_store_.set_requires_grad(true);
  d_store_.zero_grad();
  Var loss;
  {
    std::optional<ad::ConstantOperandScope> constant_weights;
    if (config_.reuse_packed_weights) constant_weights.emplace({g_store_.value_span(), d_store_.value_span()});
    {
      // No gradient flows into G in this step, so only the generated sequence is needed: keep a
      // copy and give the generator's intermediates back to the arena now (PyTorch frees them
      // as it goes under no_grad). At H=1024, B=120 that is a third of the step's tape.
      ad::NoGrad no_grad;
      ad::TapeScope discarded;
      fake_ = generate().val();
    }
    Var fake = tp.external(fake_.data(), nullptr, fake_.rows(), fake_.cols());
    Var real = tp.external(real_.data(), nullptr, real_.rows(), real_.cols());
    Scores sr = score(kinematics(real), wj, wm);
    Scores sf = score(kinematics(fake), wj, wm);
    loss = ad::add(ad::add(ad::add(ad::hinge_real(sr.joint), ad::hinge_fake(sf.joint)),
                           ad::add(ad::hinge_real(sr.marginal), ad::hinge_fake(sf.marginal))),
                   ad::add(ad::hinge_real(sr.frame), ad::hinge_fake(sf.frame)));
    tp.backward(loss);
  }
  if (capture_gradients) d_grad = flatten(d_store_, d_store_.grads());
  adam_d_.step();
  const double value = loss.val()(0, 0);
  tp.clear();
  return value;
}

double PeerGAN::g_step(Window wj, Window wm) {
  ad::Tape& tp = ad::tape();
  tp.clear();
  d_store_.set_requires_grad(false);  // D frozen: gradients flow through it, not into it
  g_store_.zero_grad();
  Var loss;
  {
    std::optional<ad::ConstantOperandScope> constant_weights;
    if (config_.reuse_packed_weights) constant_weights.emplace({g_store_.value_span(), d_store_.value_span()});
    Var fake = generate();
    Scores sf = score(kinematics(fake), wj, wm);
    Var adv = ad::neg(ad::add(ad::add(ad::mean_all(sf.joint), ad::mean_all(sf.marginal)), ad::mean_all(sf.frame)));
    Var real = tp.external(real_.data(), nullptr, real_.rows(), real_.cols());
    loss = ad::add(adv, ad::scale(ad::mse(fake, real), Real(1e-2)));
    tp.backward(loss);
  }
  if (capture_gradients) g_grad = flatten(g_store_, g_store_.grads());
  adam_g_.step();
  const double value = loss.val()(0, 0);
  tp.clear();
  d_store_.set_requires_grad(true);
  return value;
}

StepResult PeerGAN::iteration(IterWindows* windows) {
  IterWindows w;
  w.d[0] = next_window();
  w.d[1] = next_window();
  StepResult r;
  r.d_loss = d_step(w.d[0], w.d[1]);
  w.g[0] = next_window();
  w.g[1] = next_window();
  r.g_loss = g_step(w.g[0], w.g[1]);
  if (windows) *windows = w;
  return r;
}

StepResult PeerGAN::iteration_at(Index tau) {
  ad::check_shape(tau >= 1 && tau <= config_.frames, "PeerGAN::iteration_at", "window length out of range");
  const Window w{0, tau};
  StepResult r;
  r.d_loss = d_step(w, w);
  r.g_loss = g_step(w, w);
  return r;
}

bench_hooks::OneIteration one_iteration(int hidden, int batch, std::uint64_t seed, const std::vector<double>* g_init,
                                        const std::vector<double>* d_init) {
  PeerConfig c;
  c.hidden = hidden;
  c.batch = batch;
  c.seed = seed;
  PeerGAN gan(c);
  auto load = [](ad::ParamStore& s, const std::vector<double>* w) {
    if (w == nullptr) return;
    ad::check_shape(w->size() == flatten(s, s.values()).size(), "one_iteration", "weight count differs");
    std::size_t i = 0;
    for (const ad::ParamInfo& p : s.params())
      for (Index j = 0; j < p.rows * p.cols; ++j) s.values()[p.offset + static_cast<std::size_t>(j)] = static_cast<Real>((*w)[i++]);
  };
  auto save = [](const ad::ParamStore& s) { return flatten(s, s.values()); };
  load(gan.g_params(), g_init);
  load(gan.d_params(), d_init);
  bench_hooks::OneIteration r;
  r.g_init = save(gan.g_params());
  r.d_init = save(gan.d_params());
  gan.capture_gradients = true;
  StepResult s = gan.iteration();
  r.d_loss = s.d_loss;
  r.g_loss = s.g_loss;
  r.d_grad = std::move(gan.d_grad);
  r.g_grad = std::move(gan.g_grad);
  r.g_after = save(gan.g_params());
  r.d_after = save(gan.d_params());
  return r;
}

}  // namespace bench
SUHMO_END
