// Layers: gradient checks of every nn layer on tiny sizes, the fused LSTM cell against its
// composite of primitive ops, and the KV cache against full recomputation.
#include <utility>

#include "nn/attention.hpp"
#include "nn/layers.hpp"
#include "nn/lstm.hpp"
#include "tests/gradcheck.hpp"
#include "tests/module_check.hpp"

using namespace suhmo;
using namespace suhmo::ad;


TEST_CASE("Linear, LayerNorm and MLP pass the gradient check", "[gradcheck][layers]") {
  std::mt19937_64 rng(1);
  {
    ParamStore store;
    nn::Linear lin(store, "lin", 4, 3, rng);
    test::check_module("Linear", store, {test::randn(5, 4, rng)}, [&](auto& x) { return lin(x[0]); });
  }
  {
    ParamStore store;
    nn::Linear lin(store, "lin", 4, 3, rng, {true, nn::Init::KaimingNormal, true});
    // Spectral norm updates u on every training forward; freeze it by running the check under
    // a fixed u: the gradient treats u, v as constants, like PyTorch.
    // The check differentiates with u and v held constant (as PyTorch does), so restore u
    // before every evaluation; and u is state, not a parameter: it is excluded from the check.
    {
      TapeScope scope;  // converge u first, so the training forward's own iteration barely moves it
      for (int i = 0; i < 200; ++i) lin.effective_weight();
    }
    Mat u = lin.spectral_u();
    test::check_module("Linear (spectral norm)", store, {test::randn(5, 4, rng)}, [&](auto& x) {
      lin.spectral_u() = u;
      return lin(x[0]);
    });
  }
  {
    ParamStore store;
    nn::LayerNorm ln(store, "ln", 5);
    test::randn(1, 5, rng);
    ln.gain().value() = test::randn(1, 5, rng);
    ln.bias().value() = test::randn(1, 5, rng);
    test::check_module("LayerNorm", store, {test::randn(3, 5, rng)}, [&](auto& x) { return ln(x[0]); });
  }
  {
    ParamStore store;
    nn::MLP mlp(store, "mlp", {4, 6, 5, 2}, rng, {true, 0.01, nn::Init::KaimingNormal, false});
    test::check_module("MLP with LayerNorm", store, {test::randn(3, 4, rng)}, [&](auto& x) { return mlp(x[0]); });
    REQUIRE_NOTHROW(store.find("mlp.0.weight"));
    REQUIRE_NOTHROW(store.find("mlp.1.weight"));  // LayerNorm at nn.Sequential position 1
    REQUIRE_NOTHROW(store.find("mlp.3.weight"));
    REQUIRE_NOTHROW(store.find("mlp.6.weight"));
  }
}

TEST_CASE("LSTM over a sequence passes the gradient check", "[gradcheck][layers]") {
  std::mt19937_64 rng(2);
  const Index T = 3, B = 2, I = 3, H = 4;
  ParamStore store;
  nn::LSTM lstm(store, "lstm", I, H, rng);
  test::check_module("LSTM T=3", store, {test::randn(T * B, I, rng), test::randn(B, 2 * H, rng, 0.5)},
              [&](auto& x) { return lstm.run(x[0], T, x[1]); });
}

namespace {
/// The LSTM step written with primitive ops only: the reference for the fused cell.
Var composite_lstm_step(Var x_proj, Var state, Var w_hh) {
  const Index H = w_hh.cols();
  Var h = slice_cols(state, 0, H), c = slice_cols(state, H, H);
  Var gates = add(x_proj, matmul_nt(h, w_hh));
  Var i = sigmoid(slice_cols(gates, 0, H)), f = sigmoid(slice_cols(gates, H, H));
  Var g = tanh(slice_cols(gates, 2 * H, H)), o = sigmoid(slice_cols(gates, 3 * H, H));
  Var c2 = add(mul(f, c), mul(i, g));
  return concat_cols({mul(o, tanh(c2)), c2});
}
}  // namespace

TEST_CASE("the fused LSTM cell equals its composite of primitive ops", "[layers]") {
  std::mt19937_64 rng(3);
  const Index B = 3, H = 5;
  Mat xp = test::randn(B, 4 * H, rng), st = test::randn(B, 2 * H, rng), w = test::randn(4 * H, H, rng, 0.3);
  Mat R = test::randn(B, 2 * H, rng);
  auto run = [&](bool fused) {
    tape().clear();
    Var a = tape().variable(xp), s = tape().variable(st), W = tape().variable(w);
    Var y = fused ? nn::lstm_cell(a, s, W) : composite_lstm_step(a, s, W);
    Var loss = sum_all(mul(y, tape().constant(R)));
    tape().backward(loss);
    std::vector<Mat> out = {y.val(), a.grad(), s.grad(), W.grad()};
    tape().clear();
    return out;
  };
  auto fused = run(true), composite = run(false);
  for (std::size_t i = 0; i < fused.size(); ++i) {
    INFO("tensor " << i << " max diff " << (fused[i] - composite[i]).cwiseAbs().maxCoeff());
    CHECK(fused[i].isApprox(composite[i], 1e-12));
  }
}

TEST_CASE("the fused LSTM sequence from a zero state (step 0 skips W_hh) equals stepping the cell", "[layers]") {
  std::mt19937_64 rng(13);
  // B = 300: the backward undoes the 5 steps in chunks (3 steps, then 2) of about 1024 rows.
  const auto sizes = GENERATE(std::pair<Index, Index>{4, 3}, std::pair<Index, Index>{5, 300});
  const Index T = sizes.first, B = sizes.second;
  const Index I = 2, H = 5;
  INFO("T " << T << " B " << B);
  ParamStore store;
  nn::LSTM lstm(store, "lstm", I, H, rng);
  Mat x = test::randn(T * B, I, rng), R = test::randn(B, 2 * H, rng);
  auto run = [&](bool fused) {
    tape().clear();
    store.zero_grad();
    Var xv = tape().variable(x), s = tape().variable(Mat::Zero(B, 2 * H));
    Var y;
    if (fused) {
      y = lstm.run(xv, T, s);
    } else {
      Var proj = lstm.project_input(xv), state = s;
      for (Index t = 0; t < T; ++t) state = lstm.step_projected(slice_rows(proj, t * B, B), state);
      y = state;
    }
    tape().backward(sum_all(mul(y, tape().constant(R))));
    std::vector<Mat> out = {y.val(), xv.grad(), s.grad(), MatMap(store.grads(), 1, static_cast<Index>(store.size()))};
    tape().clear();
    return out;
  };
  auto fused = run(true), stepped = run(false);
  for (std::size_t i = 0; i < fused.size(); ++i) {
    INFO("tensor " << i << " max diff " << (fused[i] - stepped[i]).cwiseAbs().maxCoeff());
    CHECK(fused[i].isApprox(stepped[i], 1e-12));
  }
}

TEST_CASE("attention layers pass the gradient check", "[gradcheck][layers]") {
  std::mt19937_64 rng(4);
  const Index B = 2, T = 3, d = 4;
  ParamStore store;
  nn::Attention att(store, "att", d, rng);
  test::check_module("self-attention (causal)", store, {test::randn(B * T, d, rng)}, [&](auto& x) { return att(x[0], x[0], B, true); });
  test::check_module("batch-cross attention", store, {test::randn(B * T, d, rng)},
              [&](auto& x) { return att(x[0], nn::pair_swap_sequences(x[0], B), B, true); });
}

namespace {
/// Step t of B batch-major sequences of T steps (rows b*T + t of X), as a (B, d) matrix.
Mat step_of(const Mat& X, Index B, Index T, Index t) {
  Mat step(B, X.cols());
  for (Index b = 0; b < B; ++b) step.row(b) = X.row(b * T + t);
  return step;
}
}  // namespace

TEST_CASE("the KV cache gives what full recomputation gives", "[layers]") {
  std::mt19937_64 rng(5);
  const Index B = 4, T = 70, d = 6;  // T beyond the cache's initial capacity: growth is exercised
  ParamStore store;
  nn::Attention att(store, "att", d, rng);
  Mat X = test::randn(B * T, d, rng);
  tape().clear();
  NoGrad ng;
  Mat full = att(tape().constant(X), tape().constant(X), B, true).val();
  nn::KVCache cache;
  cache.reset(B, d);
  double worst = 0;
  for (Index t = 0; t < T; ++t) {
    TapeScope scope;
    Var s = tape().constant(step_of(X, B, T, t));
    Mat y = att.decode(s, s, cache).val();
    for (Index b = 0; b < B; ++b) worst = std::max(worst, (y.row(b) - full.row(b * T + t)).cwiseAbs().maxCoeff());
  }
  INFO("max |cached - full| = " << worst);
  CHECK(worst < 1e-12);
  tape().clear();
}

TEST_CASE("a windowed KV cache attends to exactly the last W steps", "[layers]") {
  std::mt19937_64 rng(6);
  const Index B = 3, T = 40, d = 5, W = 7;
  ParamStore store;
  nn::Attention att(store, "att", d, rng);
  Mat X = test::randn(B * T, d, rng);
  tape().clear();
  NoGrad ng;
  nn::KVCache cache;
  cache.reset(B, d, 2, W);  // capacity 2: growth up to the window is exercised too
  double worst = 0;
  for (Index t = 0; t < T; ++t) {
    TapeScope scope;
    Var s = tape().constant(step_of(X, B, T, t));
    Mat y = att.decode(s, s, cache).val();
    REQUIRE(cache.length() == std::min<Index>(t + 1, W));
    // Reference: the last query attending (unmasked) to the last min(t+1, W) steps, recomputed.
    const Index n = std::min<Index>(t + 1, W);
    Mat recent(B * n, d);
    for (Index b = 0; b < B; ++b) recent.middleRows(b * n, n) = X.middleRows(b * T + t + 1 - n, n);
    Mat ref = att(tape().constant(recent), tape().constant(recent), B, true).val();
    for (Index b = 0; b < B; ++b) worst = std::max(worst, (y.row(b) - ref.row(b * n + n - 1)).cwiseAbs().maxCoeff());
    // slot() lists the held steps oldest first: slot(n-1) holds step t's key, slot(0) step t+1-n's.
    Mat newest_key = att.key(s).val(), oldest_key = att.key(tape().constant(step_of(X, B, T, t + 1 - n))).val();
    for (Index b = 0; b < B; ++b) {
      REQUIRE((cache.keys(b).row(cache.slot(n - 1)) - newest_key.row(b)).cwiseAbs().maxCoeff() < 1e-12);
      REQUIRE((cache.keys(b).row(cache.slot(0)) - oldest_key.row(b)).cwiseAbs().maxCoeff() < 1e-12);
    }
  }
  INFO("max |windowed cache - recomputed last W| = " << worst);
  CHECK(worst < 1e-12);
  tape().clear();
}
