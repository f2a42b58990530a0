// The benchmark model: the PyTorch peer's GAN (../shared/bench/torch_suhmo_step.py) rebuilt from
// the engine's nn layers, so `suhmo bench` times exactly the iteration the peer times.
//
//   G  : LSTMCell(2*136 + H -> H) stepped T times on [p, v, pair_max(h_prev)], h0 = z = 0.1 N(0,1),
//        c0 = 0; head Linear(H,H) - LeakyReLU(0.2) - Linear(H,136) gives v; p += v.
//   Dj : LSTM(408 -> H) over one random window (tau ~ U{5..T}, start ~ U{0..T-tau}) of the
//        kinematic features [p, v, a], pair_max of the final h, head Linear(H,H)-LReLU-Linear(H,1).
//   Dm : the same without the pair max.      Df : MLP 408-H-H-1 (LeakyReLU 0.2) on all B*T frames.
//   Hinge losses, Adam (0.5, 0.999), lr 2e-5 (G) / 1e-5 (D), 1e-2 x MSE(fake, real) on G.
//   One iteration = one D step (real + fake, fake under no_grad) + one G step (D frozen).
//
// Sequences are time-major here (row t*B + b), so a window is one contiguous row slice.
// Compiled once per precision (the file lives in the real_f32 / real_f64 inline namespaces).
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "nn/layers.hpp"
#include "nn/lstm.hpp"
#include "nn/optim.hpp"
#include "bench/hooks.hpp"

SUHMO_BEGIN
namespace bench {

using ad::Var;
inline constexpr Index kFrame = 136;         // 68 landmarks x (x, y)
inline constexpr Index kFeature = 3 * kFrame;  // [p, v, a]

struct PeerConfig {
  Index hidden = 256;
  Index batch = 32;
  Index frames = 40;  // T
  std::uint64_t seed = 0;
  /// Each step declares its weights constant (ad::ConstantOperandScope), so a weight used by
  /// several products is packed once per step. Off: every product packs its operands.
  bool reuse_packed_weights = true;
};

struct Window {
  Index start = 0, tau = 0;
};

/// The windows of one iteration, in the order the peer draws them: D step (Dj, Dm), G step (Dj, Dm).
struct IterWindows {
  Window d[2], g[2];
};

/// Analytic count of the GEMM flops (2 m n k per product, forward and the backward products that
/// are actually needed: no input gradient of the real data, no weight gradient of a frozen D).
double iteration_gemm_flops(const PeerConfig& c, const IterWindows& w);

/// The window lengths the peer draws: uniform in [kShortestWindow, T].
inline constexpr Index kShortestWindow = 5;

struct StepResult {
  double d_loss = 0, g_loss = 0;
};

class PeerGAN {
 public:
  explicit PeerGAN(const PeerConfig& config);

  /// Draws the next window from the internal generator (or from preset windows, in order).
  Window next_window();
  void preset_windows(std::vector<Window> w) { preset_ = std::move(w), preset_at_ = 0; }

  /// One D step + one G step. `windows` receives the windows used.
  StepResult iteration(IterWindows* windows = nullptr);
  /// One D step + one G step with all four windows [0, tau), leaving the window draws untouched:
  /// the benchmark's warm-up runs the shortest and the longest windows, so that every buffer
  /// reaches the size no later iteration exceeds.
  StepResult iteration_at(Index tau);
  double d_step(Window wj, Window wm);
  double g_step(Window wj, Window wm);

  ad::ParamStore& g_params() { return g_store_; }
  ad::ParamStore& d_params() { return d_store_; }
  const PeerConfig& config() const { return config_; }
  /// Noise and data come from a double-precision generator, so the float32 and float64 builds of
  /// this class see identical inputs (weights are copied across by the precision check).
  void reseed_noise(std::uint64_t seed) { noise_rng_.seed(seed); }

  /// When set, each step copies its store's gradients (after backward, before Adam) here.
  bool capture_gradients = false;
  std::vector<double> d_grad, g_grad;

 private:
  Var generate();                  // fake positions (T*B, 136), time-major
  Var kinematics(Var positions);   // (T*B, 136) -> (T*B, 408)
  struct Scores {
    Var joint, marginal, frame;
  };
  Scores score(Var features, Window wj, Window wm);
  Var seq_score(nn::LSTM& lstm, nn::MLP& head, bool joint, Var features, Window w);

  PeerConfig config_;
  nn::Rng rng_;
  std::mt19937_64 noise_rng_, window_rng_;
  ad::ParamStore g_store_, d_store_;
  // G
  nn::LSTM g_cell_;
  nn::MLP g_out_;
  // Ds
  nn::LSTM dj_lstm_, dm_lstm_;
  nn::MLP dj_head_, dm_head_, df_;
  nn::Adam adam_g_, adam_d_;
  // data: the random walk, time-major (T*B, 136) targets and the first frame (B, 136)
  Mat real_, p0_, v0_, z_;
  Mat fake_;  // the D step's generated sequence, kept outside the tape (d_step)
  std::vector<Var> parts_, steps_;  // reused: no allocation per step
  std::vector<Window> preset_;
  std::size_t preset_at_ = 0;
};

/// One iteration of the model in this precision; weights from `g_init`/`d_init` when given.
bench_hooks::OneIteration one_iteration(int hidden, int batch, std::uint64_t seed, const std::vector<double>* g_init,
                                        const std::vector<double>* d_init);

}  // namespace bench
SUHMO_END
