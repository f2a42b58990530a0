// Data-parallel training equals single-process training (float32). Run by ctest as
//   mpirun --allow-run-as-root --oversubscribe -np 2 suhmo_tests_mpi
// (label mpi): every rank trains the same model twice, alone on the whole batch and together
// with the other ranks on its share of it, and compares losses and weights after every step.
//
// Tolerance: the two differ only in float32 summation order (a batch's sums split between ranks,
// products over fewer rows), about 1e-7 relative in the first step. A GAN's steps amplify such
// differences: at the default learning rates (2e-4 / 1e-4) 20 iterations end with losses and
// gradient norms within 2.4e-5 relative and weights within 1e-5 (measured, both variants), so
// kTolerance = 2e-4 leaves a margin of 8x; at 1e-3 the difference doubles every iteration and
// reaches 0.3 by iteration 20, so the test keeps the default rates. A wrong row share, a missed
// average or augmentation drawn per rank moves the first step's losses by far more than 2e-4.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "data/synth.hpp"
#include "dist/process_group.hpp"
#include "models/trainer.hpp"

using namespace suhmo;

namespace {

constexpr double kTolerance = 2e-4;
constexpr int kIterations = 20;

/// A small model with every part that touches the batch's rows on: spectral norm, pairs, D
/// augmentation with noise, burn-in, velocity, (RNN) travel and spread moments (batch statistics), the weight average,
/// G's noise input (one batch's draw shared out).
struct Setup {
  models::ModelConfig model;
  models::TrainConfig train;
  std::vector<Track> tracks;
};

Setup setup(models::Variant variant) {
  Setup s;
  s.model.variant = variant;
  s.model.hidden = 16;
  s.model.embed = 16;
  s.model.embed_d = 8;
  s.model.pred_len = 8;
  s.model.max_observed = 3;
  s.model.min_window = 3;
  s.model.velocity_modes = 4;
  s.model.noise_dim = 2;
  s.train.batch = 8;
  s.train.d_augment = 0.5;
  s.train.d_augment_noise = 1e-3;
  s.train.burn_in = 6;
  s.train.lambda_speed = 0.1;
  // The travel and spread terms on the RNN only: with the travel term the Transformer's tiny run agrees to 2e-7 in its first
  // iterations, but amplifies the float32 differences past kTolerance by iteration 15 (measured).
  if (variant == models::Variant::Rnn) {
    s.train.lambda_travel = 0.1;
    s.train.travel_lag = 3;
    s.train.lambda_spread = 0.1;
  }
  s.train.ema_decay = 0.9;
  data::SynthOptions o;
  o.clips = 4;
  o.frames = 120;
  o.seed = 3;
  s.tracks = data::synthesise(o);
  return s;
}

double relative(double a, double b, double scale) { return std::abs(a - b) / std::max(scale, 1e-6); }

/// Largest |a - b| over a store, relative to its largest |a|.
double store_difference(const ad::ParamStore& a, const ad::ParamStore& b) {
  double diff = 0, scale = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff = std::max(diff, static_cast<double>(std::abs(a.values()[i] - b.values()[i])));
    scale = std::max(scale, static_cast<double>(std::abs(a.values()[i])));
  }
  return diff / std::max(scale, 1e-6);
}

void check_equivalent(models::Variant variant) {
  dist::ProcessGroup& group = dist::ProcessGroup::world();
  REQUIRE(group.launched());
  REQUIRE(group.size() >= 2);
  const Setup s = setup(variant);
  models::Trainer alone(s.model, s.train, s.tracks);
  models::Trainer shared(s.model, s.train, s.tracks, &group);
  double loss_diff = 0;
  // No REQUIRE until every rank has taken every step: a rank that left early would leave the
  // others waiting in a collective.
  std::vector<models::StepStats> a(kIterations), b(kIterations);
  for (int i = 0; i < kIterations; ++i) {
    a[i] = alone.step();
    b[i] = shared.step();
    for (auto [x, y] : {std::pair{a[i].d_loss, b[i].d_loss}, {a[i].g_loss, b[i].g_loss}, {a[i].g_speed, b[i].g_speed},
                        {a[i].g_travel, b[i].g_travel}, {a[i].g_spread, b[i].g_spread}, {a[i].g_grad_norm, b[i].g_grad_norm}, {a[i].d_grad_norm, b[i].d_grad_norm}})
      loss_diff = std::max(loss_diff, relative(x, y, std::max(std::abs(x), 1.0)));
  }
  INFO("rank " << group.rank() << " of " << group.size() << ", " << models::to_string(variant));
  for (int i = 0; i < kIterations; ++i) {
    CHECK(a[i].observed == b[i].observed);
    CHECK(a[i].burn_in == b[i].burn_in);
    CHECK(a[i].augmented_real == b[i].augmented_real);
    CHECK(a[i].augmented_g == b[i].augmented_g);
  }
  const double g_diff = store_difference(alone.generator().params(), shared.generator().params());
  const double d_diff = store_difference(alone.discriminators().params(), shared.discriminators().params());
  const double ema_diff = store_difference(alone.averaged_generator().params(), shared.averaged_generator().params());
  if (group.root())
    std::printf("%s, %d ranks, batch %d, %d iterations: largest relative difference of losses and gradient norms %.2e, "
                "of G's weights %.2e, D's %.2e, G's average %.2e (tolerance %.0e)\n",
                models::to_string(variant), group.size(), s.train.batch, kIterations, loss_diff, g_diff, d_diff, ema_diff, kTolerance);
  CHECK(loss_diff < kTolerance);
  CHECK(g_diff < kTolerance);
  CHECK(d_diff < kTolerance);
  CHECK(ema_diff < kTolerance);
  // The run trained: the weights moved from their start (a test of a frozen model would pass).
  models::Trainer start(s.model, s.train, s.tracks);
  CHECK(store_difference(start.generator().params(), shared.generator().params()) > 1e-3);
  // Both trainers ended on the same augmentation and window draws: the next batch is the same.
  CHECK(a.back().augmented_fake == b.back().augmented_fake);
}

}  // namespace

TEST_CASE("data-parallel training matches one process on the whole batch: RNN", "[mpi]") {
  check_equivalent(models::Variant::Rnn);
}

TEST_CASE("data-parallel training matches one process on the whole batch: Transformer", "[mpi]") {
  check_equivalent(models::Variant::Transformer);
}

TEST_CASE("a batch is shared out in equal, even row ranges", "[mpi]") {
  CHECK(models::batch_share(8, 1, 2).first == 4);
  CHECK(models::batch_share(8, 1, 2).rows == 4);
  CHECK(models::batch_share(12, 2, 3).first == 8);
  CHECK_THROWS_AS(models::batch_share(6, 0, 2), std::invalid_argument);  // 3 rows: a pair would be split
}
