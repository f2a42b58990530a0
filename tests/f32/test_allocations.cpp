// Heap allocations of a training step after warm-up (float32 build, the one that trains).
//
// The tape keeps every value, gradient, node and backward closure in its arena; tape().clear()
// rewinds it and keeps the blocks, and parameters, gradients and Adam moments live in the
// ParamStore's fixed arrays. So once a step has run, the next step of the same shape should
// not touch the heap at all. alloc_counter.cpp counts every heap block (operator new in all its
// forms and the malloc family Eigen uses), on every thread.
//
// To see where a step allocates:  suhmo_tests_f32 "[alloc-trace]" -s   (call stacks with file:line).
#include <catch2/catch.hpp>

#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "autograd/gemm.hpp"
#include "autograd/ops.hpp"
#include "data/synth.hpp"
#include "models/trainer.hpp"
#include "nn/layers.hpp"
#include "nn/lstm.hpp"
#include "nn/optim.hpp"
#include "bench/alloc_counter.hpp"

using namespace suhmo;
using ad::Var;
using alloc_counter::AllocCounts;
using alloc_counter::alloc_counts;

namespace {

/// Keeps the optimiser from eliding a new/delete or malloc/free pair (GCC's -fallocation-dce).
void escape(void* p) { asm volatile("" : : "g"(p) : "memory"); }

/// nn::LSTM over T=10 steps + an MLP head on every hidden state, MSE to targets, backward,
/// clipping and Adam: the shape of the SUHMo generator's recurrence, small.
struct TinyLstmModel {
  static constexpr Index kSteps = 10, kBatch = 4, kInput = 3, kHidden = 16;

  ad::ParamStore store;
  nn::Rng rng{5};
  nn::LSTM lstm{store, "lstm", kInput, kHidden, rng};
  nn::MLP head{store, "head", {kHidden, kHidden, 1}, rng, nn::MLPOptions{true}};  // with LayerNorm
  nn::Adam adam{store, nn::AdamOptions{1e-3}};
  Mat inputs, targets;
  std::vector<Var> hidden;

  TinyLstmModel() {
    std::mt19937_64 data(3);
    std::normal_distribution<double> n(0.0, 1.0);
    inputs.resize(kSteps * kBatch, kInput);
    targets.resize(kSteps * kBatch, 1);
    for (Index i = 0; i < inputs.size(); ++i) inputs.data()[i] = static_cast<Real>(n(data));
    for (Index i = 0; i < targets.size(); ++i) targets.data()[i] = static_cast<Real>(n(data));
    hidden.reserve(kSteps);  // the caller's containers must keep their capacity too
  }

  double step() {
    ad::tape().clear();
    store.zero_grad();
    Var x = ad::tape().constant(inputs);
    Var proj = lstm.project_input(x);  // one GEMM for all steps
    Var state = lstm.zero_state(kBatch);
    hidden.clear();
    for (Index t = 0; t < kSteps; ++t) {
      state = lstm.step_projected(ad::slice_rows(proj, t * kBatch, kBatch), state);
      hidden.push_back(nn::lstm_hidden(state));
    }
    Var loss = ad::mse(head(ad::concat_rows(hidden)), ad::tape().constant(targets));
    ad::tape().backward(loss);
    nn::clip_grad_norm(store, 1.0);
    adam.step();
    return loss.val()(0, 0);
  }
};

std::vector<Track> tiny_tracks() {
  data::SynthOptions o;
  o.clips = 4;
  o.frames = 120;
  o.seed = 3;
  return data::synthesise(o);
}

std::unique_ptr<models::Trainer> tiny_trainer(models::Variant variant) {
  models::ModelConfig c;
  c.variant = variant;
  c.hidden = 16;
  c.embed = 16;
  c.embed_d = 16;
  c.pred_len = 8;
  models::TrainConfig t;
  t.batch = 4;
  t.seed = 9;
  return std::make_unique<models::Trainer>(c, t, tiny_tracks());
}

struct StepCounts {
  std::uint64_t min_blocks = ~std::uint64_t(0), max_blocks = 0, total_blocks = 0, max_news = 0, max_bytes = 0;
  int steps = 0;
  void add(const AllocCounts& d) {
    min_blocks = std::min(min_blocks, d.blocks);
    max_blocks = std::max(max_blocks, d.blocks);
    max_news = std::max(max_news, d.news);
    max_bytes = std::max(max_bytes, d.bytes);
    total_blocks += d.blocks;
    ++steps;
  }
};

/// Warm-up steps, then per-step counts over `measured` steps. The SUHMo step draws a random
/// number of observed frames and random windows, so its graph changes from step to step: the
/// warm-up must be long enough for the arena to have grown to the largest one.
template <class Step>
StepCounts measure(Step&& step, int warmup, int measured) {
  for (int i = 0; i < warmup; ++i) step();
  StepCounts c;
  for (int i = 0; i < measured; ++i) {
    AllocCounts before = alloc_counts();
    step();
    c.add(alloc_counts() - before);
  }
  return c;
}

// Measured per warm step (float32, g++ 12, Eigen 3.4, -march=native; the maximum over OMP_NUM_THREADS
// 1 and 2). The bounds keep regressions out.
// The plain LSTM step allocates nothing (asserted below); the SUHMo trainer
// still allocates (per-step std::vector<Var> lists in models/ and the data pipeline), so its
// [!mayfail] case states the goal and this bound keeps it from growing.
// To see where the blocks come from: suhmo_tests_f32 "[alloc-trace]" -s
constexpr std::uint64_t kLstmBlocksPerStep = 0;       // 1 and 2 threads
constexpr std::uint64_t kTrainerBlocksPerStep = 600;  // RNN variant; measured 248..262 (1 and 2 threads)

}  // namespace

TEST_CASE("the allocation counter counts new, new[], aligned new and malloc", "[alloc]") {
  if (!alloc_counter::alloc_counting_available()) {
    WARN("allocation counting is not available in this build (sanitizer): skipped");
    return;
  }
  AllocCounts before = alloc_counts();
  auto* a = new int(1);
  auto* b = new double[7];
  struct alignas(128) Wide {
    char c[128];
  };
  auto* w = new Wide;
  auto* n = new (std::nothrow) int(2);
  void* m = std::malloc(10);
  Mat e(40, 40);  // Eigen allocates with malloc
  for (void* p : {static_cast<void*>(a), static_cast<void*>(b), static_cast<void*>(w), static_cast<void*>(n), m,
                  static_cast<void*>(e.data())})
    escape(p);
  AllocCounts d = alloc_counts() - before;
  REQUIRE(reinterpret_cast<std::uintptr_t>(w) % 128 == 0);
  delete a;
  delete[] b;
  delete w;
  delete n;
  std::free(m);
  e.resize(0, 0);
  CHECK(d.news == 4);
  CHECK(d.blocks == 6);
}

namespace {
// The counts below are the engine's and the models' own, on the default back end where it is
// allocation-free (the AVX-512 kernel), else on Eigen's: oneDNN's per-product blocks are bounded
// in test_gemm_onednn.cpp.
ad::GemmBackend allocation_free_backend() {
  return ad::gemm_backend_available(ad::GemmBackend::avx512) ? ad::GemmBackend::avx512 : ad::GemmBackend::eigen;
}

StepCounts lstm_step_counts() {
  ad::GemmBackendScope backend(allocation_free_backend());
  TinyLstmModel model;
  double first = model.step();
  StepCounts c = measure([&] { model.step(); }, 3, 5);
  double last = model.step();
  CHECK(last < first);  // it is a real training step
  ad::tape().clear();
  return c;
}
StepCounts trainer_step_counts(models::Variant variant) {
  ad::GemmBackendScope backend(allocation_free_backend());
  auto trainer = tiny_trainer(variant);
  StepCounts c = measure([&] { REQUIRE(trainer->step().finite()); }, 20, 10);
  ad::tape().clear();
  return c;
}
}  // namespace

#define SUHMO_REPORT_COUNTS(what, c)                                                                            \
  INFO(what << ", per step after warm-up: " << c.min_blocks << ".." << c.max_blocks << " heap blocks (mean "     \
            << c.total_blocks / c.steps << ", " << c.max_news << " through new, up to " << c.max_bytes \
            << " bytes); tape arena " << ad::tape().arena().bytes_reserved() << " bytes reserved")

TEST_CASE("a training step of a small LSTM model allocates no more heap blocks than measured", "[alloc]") {
  if (!alloc_counter::alloc_counting_available()) {
    WARN("allocation counting is not available in this build (sanitizer): skipped");
    return;
  }
  StepCounts c = lstm_step_counts();
  SUHMO_REPORT_COUNTS("LSTM model", c);
  CHECK(c.max_blocks <= kLstmBlocksPerStep);
}

// What keeps a step allocation-free: shape-error messages are built only on failure, the zero
// state and every buffer live in the arena, and small loops never open an OpenMP region (libgomp
// allocates a team for each, even with one thread).
TEST_CASE("a training step of a small LSTM model allocates no heap memory after warm-up", "[alloc]") {
  if (!alloc_counter::alloc_counting_available()) return;
  StepCounts c = lstm_step_counts();
  SUHMO_REPORT_COUNTS("LSTM model", c);
  CHECK(c.max_blocks == 0);
}

TEST_CASE("a SUHMo trainer step allocates no more heap blocks than measured", "[alloc][models]") {
  if (!alloc_counter::alloc_counting_available()) {
    WARN("allocation counting is not available in this build (sanitizer): skipped");
    return;
  }
  StepCounts c = trainer_step_counts(models::Variant::Rnn);
  SUHMO_REPORT_COUNTS("RNN trainer", c);
  CHECK(c.max_blocks <= kTrainerBlocksPerStep);
}

TEST_CASE("a SUHMo trainer step allocates no heap memory after warm-up", "[alloc][models][!mayfail]") {
  if (!alloc_counter::alloc_counting_available()) return;
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    StepCounts c = trainer_step_counts(variant);
    SUHMO_REPORT_COUNTS(models::to_string(variant) << " trainer", c);
    CHECK(c.max_blocks == 0);
  }
}

TEST_CASE("where a training step allocates (diagnostic)", "[.][alloc-trace]") {
  // Hidden: run explicitly. Prints the call stacks of one warm step of each model.
  if (!alloc_counter::alloc_counting_available()) return;
  TinyLstmModel model;
  for (int i = 0; i < 3; ++i) model.step();
  alloc_counter::alloc_trace_begin();
  model.step();
  std::size_t n = alloc_counter::alloc_trace_end();
  std::printf("==== small LSTM model step: %zu allocations\n", n);
  alloc_counter::alloc_trace_print(stdout, 24);
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    auto trainer = tiny_trainer(variant);
    for (int i = 0; i < 20; ++i) trainer->step();
    alloc_counter::alloc_trace_begin();
    trainer->step();
    n = alloc_counter::alloc_trace_end();
    std::printf("\n==== SUHMo trainer step (%s): %zu allocations\n", models::to_string(variant), n);
    alloc_counter::alloc_trace_print(stdout, 24);
  }
  ad::tape().clear();
  SUCCEED();
}
