// Cross-check against PyTorch (the llm.c pattern, engine-design.md section 5.6).
//
// scripts/make_golden.py builds small modules in PyTorch (float64, manual_seed(42)), runs one
// forward and backward of loss = sum(out * R) for a random R, and dumps inputs, parameters,
// outputs and all gradients to tests/golden/*.bin as named records. Here the same parameters
// are loaded by name into the engine's nn modules, the same computation runs on the tape, and
// every tensor must agree at rtol 1e-9 / atol 1e-10: both sides are float64 on the CPU, so
// anything looser would hide real bugs. Each comparison prints its maxdiff (llm.c's
// check_tensor); a failure also shows the first differing pairs.
//
// Sequence layouts: the fixtures store (B,T,C) batch-major as (B*T, C), the engine's layout
// for attention; nn::LSTM::run takes time-major (T*B, C) rows, so the LSTM tests permute.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "autograd/ops.hpp"
#include "nn/attention.hpp"
#include "nn/layers.hpp"
#include "nn/linear.hpp"
#include "nn/lstm.hpp"
#include "nn/optim.hpp"
#include "nn/transformer_layer.hpp"
#include "tests/temp_dir.hpp"

using namespace suhmo;
using namespace suhmo::ad;

namespace {

constexpr double kRtol = 1e-9, kAtol = 1e-10;
constexpr char kGoldenMagic[8] = {'S', 'U', 'H', 'M', 'O', 'G', 'L', 'D'};
constexpr std::uint32_t kGoldenVersion = 1;  // must match VERSION in scripts/make_golden.py
const char* const kRegenerate = "re-run scripts/make_golden.py (with /usr/bin/python3, which has torch)";

// ---------------------------------------------------------------------------------------------
// Fixture loading
// ---------------------------------------------------------------------------------------------

/// One fixture file: named float64 matrices.
class Golden {
 public:
  /// tests/golden/<fixture>.bin
  explicit Golden(const std::string& fixture) : Golden(std::string(SUHMO_SOURCE_DIR) + "/tests/golden/" + fixture + ".bin", 0) {}
  Golden(const std::string& path, int /*by path*/);
  const Mat& operator[](const std::string& name) const {
    auto it = records_.find(name);
    if (it == records_.end()) throw std::runtime_error(path_ + " has no record '" + name + "'; " + kRegenerate);
    return it->second;
  }

 private:
  std::string path_;
  std::map<std::string, Mat> records_;
};

Golden::Golden(const std::string& path, int) : path_(path) {
  std::ifstream in(path_, std::ios::binary);
  if (!in) throw std::runtime_error("missing PyTorch fixture " + path_ + "; " + kRegenerate);
  auto read = [&](void* dst, std::size_t n) {
    if (!in.read(static_cast<char*>(dst), static_cast<std::streamsize>(n)))
      throw std::runtime_error("truncated PyTorch fixture " + path_ + "; " + kRegenerate);
  };
  auto u32 = [&] {
    std::uint32_t x;
    read(&x, 4);
    return x;
  };
  char magic[8];
  read(magic, 8);
  if (std::memcmp(magic, kGoldenMagic, 8) != 0) throw std::runtime_error(path_ + " is not a golden fixture; " + kRegenerate);
  const std::uint32_t version = u32();
  if (version != kGoldenVersion)
    throw std::runtime_error(path_ + " has fixture version " + std::to_string(version) + ", this test expects " +
                             std::to_string(kGoldenVersion) + "; " + kRegenerate);
  const std::uint32_t count = u32();
  for (std::uint32_t i = 0; i < count; ++i) {
    std::string name(u32(), '\0');
    if (name.size() > 256) throw std::runtime_error("corrupt PyTorch fixture " + path_ + "; " + kRegenerate);
    read(name.data(), name.size());
    const std::uint32_t rows = u32(), cols = u32();
    if (rows == 0 || cols == 0 || std::uint64_t(rows) * cols > (1u << 24))
      throw std::runtime_error("corrupt PyTorch fixture " + path_ + "; " + kRegenerate);
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> m(rows, cols);
    read(m.data(), sizeof(double) * m.size());
    records_[name] = m.cast<Real>();
  }
}

// ---------------------------------------------------------------------------------------------
// Comparison (llm.c's check_tensor, failing through Catch)
// ---------------------------------------------------------------------------------------------

void check_tensor(const std::string& fixture, const std::string& name, const Eigen::Ref<const Mat>& got, const Mat& want) {
  INFO(fixture << ": " << name);
  REQUIRE(got.rows() == want.rows());
  REQUIRE(got.cols() == want.cols());
  double maxdiff = 0;
  Index bad = 0;
  std::ostringstream pairs;
  for (Index i = 0; i < want.size(); ++i) {
    const double a = got.data()[i], b = want.data()[i];
    const double d = std::abs(a - b);
    maxdiff = std::max(maxdiff, std::isnan(d) ? INFINITY : d);
    if (!(d <= kAtol + kRtol * std::abs(b))) {
      if (bad < 5) pairs << "  [" << i / want.cols() << "," << i % want.cols() << "] engine " << a << " torch " << b << "\n";
      ++bad;
    }
  }
  std::printf("%-18s %-28s maxdiff %.3e  %s\n", fixture.c_str(), name.c_str(), maxdiff, bad == 0 ? "OK" : "NOT OK");
  INFO("maxdiff " << maxdiff << ", " << bad << " of " << want.size() << " elements beyond rtol 1e-9 / atol 1e-10\n"
                  << pairs.str());
  CHECK(bad == 0);
}

/// Copies a fixture record into the parameter `name` of `store` (shapes must match).
void load(ParamStore& store, const std::string& name, const Mat& value) {
  Parameter p = store.find(name);
  INFO("loading " << name);
  REQUIRE(p.rows() == value.rows());
  REQUIRE(p.cols() == value.cols());
  p.value() = value;
}

/// sum(y * R): the random vector-Jacobian product the fixtures use as the loss.
Var vjp_loss(Var y, const Mat& r) { return sum_all(mul(y, tape().constant(r))); }

/// (B*T, C) batch-major rows b*T+t  <->  (T*B, C) time-major rows t*B+b.
Mat batch_to_time(const Mat& x, Index B, Index T) {
  Mat y(x.rows(), x.cols());
  for (Index b = 0; b < B; ++b)
    for (Index t = 0; t < T; ++t) y.row(t * B + b) = x.row(b * T + t);
  return y;
}
Mat time_to_batch(const Mat& x, Index B, Index T) {
  Mat y(x.rows(), x.cols());
  for (Index b = 0; b < B; ++b)
    for (Index t = 0; t < T; ++t) y.row(b * T + t) = x.row(t * B + b);
  return y;
}

/// Runs `lstm` step by step over time-major x and returns every step's h stacked time-major
/// (T*B, H) and the final [h | c] state.
std::pair<Var, Var> run_lstm(nn::LSTM& lstm, Var x_time_major, Index T, Var state) {
  const Index B = x_time_major.rows() / T;
  Var proj = lstm.project_input(x_time_major);
  std::vector<Var> hs;
  for (Index t = 0; t < T; ++t) {
    state = lstm.step_projected(slice_rows(proj, t * B, B), state);
    hs.push_back(nn::lstm_hidden(state));
  }
  return {concat_rows(hs), state};
}

struct Fresh {
  Fresh() { tape().clear(); }
  ~Fresh() { tape().clear(); }
};

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST_CASE("a missing or outdated fixture says how to regenerate it", "[parity]") {
  REQUIRE_THROWS_WITH(Golden("no_such_fixture"), Catch::Contains("missing PyTorch fixture") &&
                                                      Catch::Contains("re-run scripts/make_golden.py"));
  const std::string path = (suhmo::test::temp_dir("golden_version") / "outdated.bin").string();
  {
    std::ofstream out(path, std::ios::binary);
    const std::uint32_t header[2] = {kGoldenVersion + 1, 0};
    out.write(kGoldenMagic, 8);
    out.write(reinterpret_cast<const char*>(header), sizeof header);
  }
  REQUIRE_THROWS_WITH(Golden(path, 0), Catch::Contains("fixture version " + std::to_string(kGoldenVersion + 1)) &&
                                           Catch::Contains("re-run scripts/make_golden.py"));
  std::remove(path.c_str());
}

TEST_CASE("PyTorch parity: Linear", "[parity]") {
  Fresh fresh;
  const Golden g("linear");
  ParamStore s;
  nn::Rng rng(0);
  nn::Linear lin(s, "lin", 4, 5, rng);
  load(s, "lin.weight", g["weight"]);
  load(s, "lin.bias", g["bias"]);
  Var x = tape().variable(g["x"]);
  Var out = lin(x);
  Var loss = vjp_loss(out, g["R"]);
  tape().backward(loss);
  check_tensor("linear", "out", out.val(), g["out"]);
  check_tensor("linear", "loss", loss.val(), g["loss"]);
  check_tensor("linear", "grad.weight", lin.weight().grad(), g["grad.weight"]);
  check_tensor("linear", "grad.bias", lin.bias().grad(), g["grad.bias"]);
  check_tensor("linear", "grad.x", x.grad(), g["grad.x"]);
}

TEST_CASE("PyTorch parity: MLP with LayerNorm and LeakyReLU", "[parity]") {
  Fresh fresh;
  const Golden g("mlp");
  ParamStore s;
  nn::Rng rng(0);
  nn::MLP mlp(s, "mlp", {4, 8, 3}, rng, {.layer_norm = true, .slope = Real(0.01)});
  // nn.Sequential positions: 0 Linear, 1 LayerNorm, 2 LeakyReLU, 3 Linear.
  const std::map<std::string, std::string> names = {{"fc1", "mlp.0"}, {"ln", "mlp.1"}, {"fc2", "mlp.3"}};
  for (const auto& [torch_name, ours] : names)
    for (const char* what : {".weight", ".bias"}) load(s, ours + what, g[torch_name + what]);
  Var x = tape().variable(g["x"]);
  Var out = mlp(x);
  Var loss = vjp_loss(out, g["R"]);
  tape().backward(loss);
  check_tensor("mlp", "out", out.val(), g["out"]);
  check_tensor("mlp", "loss", loss.val(), g["loss"]);
  for (const auto& [torch_name, ours] : names)
    for (const char* what : {".weight", ".bias"})
      check_tensor("mlp", "grad." + torch_name + what, s.find(ours + what).grad(), g["grad." + torch_name + what]);
  check_tensor("mlp", "grad.x", x.grad(), g["grad.x"]);
}

TEST_CASE("PyTorch parity: LSTM, 5 steps from a random state", "[parity]") {
  Fresh fresh;
  const Golden g("lstm");
  const Index B = 3, T = 5, I = 4, H = 5;
  ParamStore s;
  nn::Rng rng(0);
  nn::LSTM lstm(s, "lstm", I, H, rng);
  const char* params[] = {"weight_ih", "weight_hh", "bias_ih", "bias_hh"};
  for (const char* p : params) load(s, std::string("lstm.") + p, g[p]);
  Var x = tape().variable(batch_to_time(g["x"], B, T));
  Var h0 = tape().variable(g["h0"]);
  Var c0 = tape().variable(g["c0"]);
  auto [out, state] = run_lstm(lstm, x, T, concat_cols({h0, c0}));
  Var c_n = slice_cols(state, H, H);
  Var loss = add(vjp_loss(out, batch_to_time(g["R"], B, T)), vjp_loss(c_n, g["Rc"]));
  tape().backward(loss);
  check_tensor("lstm", "out", time_to_batch(out.val(), B, T), g["out"]);
  check_tensor("lstm", "h_n", slice_cols(state, 0, H).val(), g["h_n"]);
  check_tensor("lstm", "c_n", c_n.val(), g["c_n"]);
  check_tensor("lstm", "loss", loss.val(), g["loss"]);
  for (const char* p : params) check_tensor("lstm", std::string("grad.") + p, s.find(std::string("lstm.") + p).grad(), g[std::string("grad.") + p]);
  check_tensor("lstm", "grad.x", time_to_batch(x.grad(), B, T), g["grad.x"]);
  check_tensor("lstm", "grad.h0", h0.grad(), g["grad.h0"]);
  check_tensor("lstm", "grad.c0", c0.grad(), g["grad.c0"]);
}

namespace {

/// nn.MultiheadAttention(d, 1, batch_first=True) with a causal mask; `cross` takes keys and
/// values from the pair-swapped batch.
void attention_parity(const std::string& fixture, Index B, bool cross) {
  Fresh fresh;
  const Golden g(fixture);
  const Index d = 6;
  ParamStore s;
  nn::Rng rng(0);
  nn::Attention attn(s, "attn", d, rng);
  const char* params[] = {"in_proj_weight", "in_proj_bias", "out_proj.weight", "out_proj.bias"};
  for (const char* p : params) load(s, std::string("attn.") + p, g[p]);
  Var x = tape().variable(g["x"]);
  Var kv = cross ? nn::pair_swap_sequences(x, B) : x;
  Var out = attn(x, kv, B, /*causal=*/true);
  Var loss = vjp_loss(out, g["R"]);
  tape().backward(loss);
  check_tensor(fixture, "out", out.val(), g["out"]);
  check_tensor(fixture, "loss", loss.val(), g["loss"]);
  for (const char* p : params)
    check_tensor(fixture, std::string("grad.") + p, s.find(std::string("attn.") + p).grad(), g[std::string("grad.") + p]);
  check_tensor(fixture, "grad.x", x.grad(), g["grad.x"]);
}

}  // namespace

TEST_CASE("PyTorch parity: causal self-attention", "[parity]") { attention_parity("attention_causal", 2, false); }

TEST_CASE("PyTorch parity: causal batch-cross attention", "[parity]") { attention_parity("attention_cross", 4, true); }

TEST_CASE("PyTorch parity: hinge GAN losses", "[parity]") {
  Fresh fresh;
  const Golden g("hinge");
  {
    Var real = tape().variable(g["real"]);
    Var fake = tape().variable(g["fake"]);
    Var loss_d = add(hinge_real(real), hinge_fake(fake));
    tape().backward(loss_d);
    check_tensor("hinge", "loss_d", loss_d.val(), g["loss_d"]);
    check_tensor("hinge", "grad_d.real", real.grad(), g["grad_d.real"]);
    check_tensor("hinge", "grad_d.fake", fake.grad(), g["grad_d.fake"]);
  }
  tape().clear();
  Var fake = tape().variable(g["fake"]);
  Var loss_g = neg(mean_all(fake));
  tape().backward(loss_g);
  check_tensor("hinge", "loss_g", loss_g.val(), g["loss_g"]);
  check_tensor("hinge", "grad_g.fake", fake.grad(), g["grad_g.fake"]);
}

TEST_CASE("PyTorch parity: 5 Adam steps on LSTM + Linear under MSE", "[parity][adam]") {
  Fresh fresh;
  const Golden g("adam_lstm");
  const Index B = 2, T = 3, I = 3, H = 4, O = 2;
  ParamStore s;
  nn::Rng rng(0);
  nn::LSTM lstm(s, "lstm", I, H, rng);
  nn::Linear head(s, "head", H, O, rng);
  for (const ParamInfo& p : s.params()) load(s, p.name, g[p.name]);
  const Mat x = batch_to_time(g["x"], B, T), y = batch_to_time(g["y"], B, T);
  nn::Adam adam(s, {.lr = 1e-2, .beta1 = 0.5, .beta2 = 0.999, .eps = 1e-8});
  Mat losses(1, 5);
  for (int step = 0; step < 5; ++step) {
    tape().clear();
    s.zero_grad();
    auto [out, state] = run_lstm(lstm, tape().constant(x), T, lstm.zero_state(B));
    Var loss = mse(head(out), tape().constant(y));
    tape().backward(loss);
    if (step == 0)
      for (const ParamInfo& p : s.params()) check_tensor("adam_lstm", "grad." + p.name, s.find(p.name).grad(), g["grad." + p.name]);
    losses(0, step) = loss.val()(0, 0);
    adam.step();
  }
  check_tensor("adam_lstm", "losses", losses, g["losses"]);
  for (const ParamInfo& p : s.params()) check_tensor("adam_lstm", "final." + p.name, s.find(p.name).value(), g["final." + p.name]);
}

namespace {

/// PyTorch's parameter names of nn.TransformerEncoderLayer / nn.TransformerDecoderLayer -> the
/// engine's (nn/transformer_layer.hpp) inside a layer called "layer". PyTorch numbers its norms
/// by position (the decoder's norm2 is the cross-attention's), the engine names them by role.
std::vector<std::pair<std::string, std::string>> transformer_names(bool decoder) {
  std::vector<std::pair<std::string, std::string>> names;
  std::vector<std::pair<std::string, std::string>> modules = {{"self_attn.", "layer.self_attn."}};
  if (decoder) modules.push_back({"multihead_attn.", "layer.cross_attn."});
  for (const auto& [torch_name, ours] : modules)
    for (const char* p : {"in_proj_weight", "in_proj_bias", "out_proj.weight", "out_proj.bias"}) names.push_back({torch_name + p, ours + p});
  std::vector<std::pair<std::string, std::string>> rest = {{"linear1.", "layer.ff.0."}, {"linear2.", "layer.ff.2."}, {"norm1.", "layer.norm_self."}};
  if (decoder) {
    rest.push_back({"norm2.", "layer.norm_cross."});
    rest.push_back({"norm3.", "layer.norm_ff."});
  } else {
    rest.push_back({"norm2.", "layer.norm_ff."});
  }
  for (const auto& [torch_name, ours] : rest)
    for (const char* p : {"weight", "bias"}) names.push_back({torch_name + p, ours + p});
  return names;
}

/// One Transformer layer (B 2, T 5, d 6, feed-forward 8; decoder memory of 3 tokens) against
/// the fixture; with `causal`, also one step at a time through decode() and its key/value cache.
void transformer_parity(const std::string& fixture, bool decoder, bool causal) {
  Fresh fresh;
  const Golden g(fixture);
  const Index B = 2, T = 5, d = 6, ff = 8;
  ParamStore s;
  nn::Rng rng(0);
  nn::TransformerLayer layer(s, "layer", d, ff, decoder, rng);
  const auto names = transformer_names(decoder);
  REQUIRE(names.size() == s.params().size());  // every parameter of the layer comes from PyTorch
  for (const auto& [torch_name, ours] : names) load(s, ours, g[torch_name]);
  Var x = tape().variable(g["x"]);
  Var memory = decoder ? tape().variable(g["memory"]) : Var();
  Var out = layer(x, B, causal, memory);
  Var loss = vjp_loss(out, g["R"]);
  tape().backward(loss);
  check_tensor(fixture, "out", out.val(), g["out"]);
  check_tensor(fixture, "loss", loss.val(), g["loss"]);
  for (const auto& [torch_name, ours] : names) check_tensor(fixture, "grad." + torch_name, s.find(ours).grad(), g["grad." + torch_name]);
  check_tensor(fixture, "grad.x", x.grad(), g["grad.x"]);
  if (decoder) check_tensor(fixture, "grad.memory", memory.grad(), g["grad.memory"]);
  if (causal) {
    // Step-wise generation gives the same outputs as the whole causal sequence.
    tape().clear();
    ad::NoGrad no_grad;
    nn::KVCache cache;
    Mat stepped(B * T, d);
    for (Index t = 0; t < T; ++t) {
      Mat x_t(B, d);
      for (Index b = 0; b < B; ++b) x_t.row(b) = g["x"].row(b * T + t);
      Mat y_t = layer.decode(tape().constant(x_t), cache).val();
      for (Index b = 0; b < B; ++b) stepped.row(b * T + t) = y_t.row(b);
    }
    check_tensor(fixture, "decode (step-wise)", stepped, g["out"]);
  }
}

}  // namespace

TEST_CASE("PyTorch parity: Transformer encoder layer", "[parity][variational]") {
  transformer_parity("transformer_encoder", false, false);
}

TEST_CASE("PyTorch parity: causal Transformer encoder layer and its step-wise decoding", "[parity][variational]") {
  transformer_parity("transformer_encoder_causal", false, true);
}

TEST_CASE("PyTorch parity: Transformer decoder layer (cross-attention to 3 memory tokens)", "[parity][variational]") {
  transformer_parity("transformer_decoder", true, false);
}

TEST_CASE("PyTorch parity: Gaussian sample and KL divergences", "[parity][variational]") {
  Fresh fresh;
  const Golden g("variational");
  // Each op on its own tape with its own random R; the records are named <op>.out, <op>.grad.<input>.
  auto run = [&](const std::string& tag, const std::vector<std::string>& inputs, auto op) {
    tape().clear();
    std::vector<Var> vars;
    for (const std::string& n : inputs) vars.push_back(tape().variable(g[n]));
    Var out = op(vars);
    Var loss = vjp_loss(out, g[tag + ".R"]);
    tape().backward(loss);
    check_tensor("variational", tag + ".out", out.val(), g[tag + ".out"]);
    check_tensor("variational", tag + ".loss", loss.val(), g[tag + ".loss"]);
    for (std::size_t i = 0; i < inputs.size(); ++i)
      check_tensor("variational", tag + ".grad." + inputs[i], vars[i].grad(), g[tag + ".grad." + inputs[i]]);
  };
  run("sample", {"mu", "logvar", "eps"}, [](const std::vector<Var>& v) { return gaussian_sample(v[0], v[1], v[2]); });
  run("kl_std", {"mu", "logvar"}, [](const std::vector<Var>& v) { return kl_standard_normal(v[0], v[1]); });
  run("kl_diag", {"mu", "logvar", "mu_p", "logvar_p"},
      [](const std::vector<Var>& v) { return kl_diag_gaussians(v[0], v[1], v[2], v[3]); });
}
