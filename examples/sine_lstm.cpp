// The hello-world of suhmo's autodiff engine: an LSTM learns to predict a noisy sine.
//
// At every step of a window the LSTM reads one value of the series and a Linear head predicts
// the next one. Training is teacher-forced: the network always reads the true previous values,
// never its own predictions. Each training step records a fresh graph on the tape, runs the
// backward pass into the ParamStore's gradients, clips them and takes an Adam step.
//
//   build/example_sine_lstm          (see docs/autograd.md for how the engine works)
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "autograd/ops.hpp"
#include "nn/linear.hpp"
#include "nn/lstm.hpp"
#include "nn/optim.hpp"

using namespace suhmo;
using ad::Var;

int main() {
  constexpr Index kWindow = 24;  // steps the LSTM is unrolled over (backpropagation through time)
  constexpr Index kBatch = 32;   // windows per training step
  constexpr Index kHidden = 32;
  constexpr int kSteps = 400, kPrintEvery = 50;
  constexpr double kNoise = 0.05;

  // The data: 2000 samples of sin(0.15 t) plus Gaussian noise.
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, kNoise);
  std::vector<Real> series(2000);
  for (std::size_t t = 0; t < series.size(); ++t) series[t] = static_cast<Real>(std::sin(0.15 * t) + noise(rng));

  // The model. Every parameter lives in one contiguous ParamStore (values, gradients, Adam moments).
  ad::ParamStore params;
  nn::Rng init(7);
  nn::LSTM lstm(params, "lstm", /*input=*/1, kHidden, init);
  nn::Linear head(params, "head", kHidden, /*out=*/1, init);
  nn::Adam adam(params, nn::AdamOptions{/*lr=*/1e-2});

  // Sequences are time-major: row t*B + b holds step t of window b.
  Mat inputs(kWindow * kBatch, 1), targets(kWindow * kBatch, 1);
  std::uniform_int_distribution<std::size_t> window_start(0, series.size() - kWindow - 1);
  std::vector<Var> hidden;
  double first_loss = 0, last_loss = 0;

  for (int step = 0; step <= kSteps; ++step) {
    for (Index b = 0; b < kBatch; ++b) {
      const std::size_t s = window_start(rng);
      for (Index t = 0; t < kWindow; ++t) {
        inputs(t * kBatch + b, 0) = series[s + t];
        targets(t * kBatch + b, 0) = series[s + t + 1];  // the next value
      }
    }

    // Forward: record the graph on the (thread's) tape. clear() forgets the previous step's
    // graph; its arena keeps the memory, so after the first step nothing is allocated.
    ad::tape().clear();
    params.zero_grad();  // gradients accumulate: reset them before each backward pass
    Var x = ad::tape().constant(inputs);
    Var proj = lstm.project_input(x);  // x W_ih^T + b for all steps at once: one GEMM
    Var state = lstm.zero_state(kBatch);  // [h | c], (B, 2H)
    hidden.clear();
    for (Index t = 0; t < kWindow; ++t) {
      state = lstm.step_projected(ad::slice_rows(proj, t * kBatch, kBatch), state);  // one fused node
      hidden.push_back(nn::lstm_hidden(state));
    }
    Var prediction = head(ad::concat_rows(hidden));  // (T*B, 1), time-major like the targets
    Var loss = ad::mse(prediction, ad::tape().constant(targets));

    // Backward and update.
    ad::tape().backward(loss);
    nn::clip_grad_norm(params, 1.0);
    adam.step();

    const double value = loss.val()(0, 0);
    if (step == 0) first_loss = value;
    last_loss = value;
    if (step % kPrintEvery == 0) std::printf("step %4d   loss %.5f\n", step, value);
  }

  // Use the trained model without recording a graph: predict the continuation of one window
  // from its own outputs (free running, under NoGrad).
  {
    ad::NoGrad no_grad;
    ad::tape().clear();
    Var state = lstm.zero_state(1);
    Mat value(1, 1);
    for (Index t = 0; t < kWindow; ++t) {  // warm up on 24 true values
      value(0, 0) = series[t];
      state = lstm.step(ad::tape().constant(value), state);
    }
    std::printf("\nfree-running prediction after %lld true values:\n  t    true     predicted\n",
                static_cast<long long>(kWindow));
    for (Index t = kWindow; t < kWindow + 8; ++t) {
      Var next = head(nn::lstm_hidden(state));
      std::printf("%4lld  %7.3f  %7.3f\n", static_cast<long long>(t), std::sin(0.15 * t), next.val()(0, 0));
      state = lstm.step(next, state);  // feed the prediction back in
    }
    ad::tape().clear();
  }

  std::printf("\nloss went from %.4f to %.4f (%.0fx lower; the noise alone costs about %.4f)\n", first_loss,
              last_loss, first_loss / last_loss, kNoise * kNoise);
  return last_loss < first_loss / 10 ? 0 : 1;
}
