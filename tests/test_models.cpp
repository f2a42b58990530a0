// SUHMo models: gradient checks of both generators and all discriminators on tiny sizes, the
// pair wiring, an L2 over-fitting run, the tiny end-to-end trainer, and resume == uninterrupted.
#include <Eigen/QR>
#include <filesystem>
#include <optional>
#include <set>
#include <unistd.h>

#include "data/synth.hpp"
#include "losses/gan_losses.hpp"
#include "losses/velocity_moments.hpp"
#include "models/animator.hpp"
#include "nn/checkpoint.hpp"
#include "models/trainer.hpp"
#include "tests/module_check.hpp"
#include "tests/temp_dir.hpp"
#include "tests/tiny_model.hpp"

using namespace suhmo;
using namespace suhmo::ad;
using models::ModelConfig;

namespace {

ModelConfig tiny(models::Variant v) { return suhmo::testing::tiny_model_config(v); }

/// Positions of a small batch (B,136) per frame, near a face in the unit square.
std::vector<Mat> frames(int count, int batch, std::mt19937_64& rng) {
  std::vector<Mat> f;
  Mat base = test::uniform(batch, 136, rng, 0.3, 0.7);
  for (int t = 0; t < count; ++t) f.push_back(base + test::randn(batch, 136, rng, 0.01));
  return f;
}

/// Stacks a list of (B,C) Vars into one (count*B, C) output for the gradient check.
Var stack(const std::vector<Var>& v) { return concat_rows(v); }

}  // namespace

TEST_CASE("both generators pass the gradient check", "[gradcheck][models]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    // paired, one-sample, paired with the anchor input, paired with a noise input
    for (int wiring = 0; wiring < 4; ++wiring) {
      const bool pair_g = wiring != 1;
      ModelConfig c = tiny(variant);
      c.pair_g = pair_g;
      c.anchor_input = wiring == 2;
      c.mean_reversion = wiring == 2 ? 0.1 : 0.0;
      c.noise_dim = wiring == 3 ? 3 : 0;
      nn::Rng rng(3);
      auto g = models::make_generator(c, rng);
      std::mt19937_64 data_rng(5);
      std::vector<Mat> in = frames(2, 4, data_rng);  // two observed frames; v0 is their difference
      std::string name = std::string(models::to_string(variant)) + (pair_g ? " G" : " G (one-sample)") +
                         (c.anchor_input ? " (anchor input, mean reversion)" : "") + (c.noise_dim > 0 ? " (noise input)" : "");
      test::check_module(name, g->params(), in, [&](const std::vector<Var>& x) {
        g->seed_noise(4);  // every evaluation sees the same noise
        models::Rollout r = models::rollout(*g, {x[0], x[1]}, sub(x[1], x[0]), 3);
        std::vector<Var> out = r.positions;
        out.insert(out.end(), r.reconstruction.begin(), r.reconstruction.end());
        return stack(out);
      }, 200);
    }
  }
}

TEST_CASE("the delta-based generator passes the gradient check", "[gradcheck][models]") {
  ModelConfig c = tiny(models::Variant::Rnn);
  c.delta = true;
  nn::Rng rng(4);
  auto g = models::make_generator(c, rng);
  std::mt19937_64 data_rng(6);
  test::check_module("delta G", g->params(), frames(1, 2, data_rng), [&](const std::vector<Var>& x) {
    Var zero = tape().constant(Mat::Zero(2, 136));
    return stack(models::rollout(*g, {x[0]}, zero, 3).positions);
  }, 200);
}

TEST_CASE("the discriminators pass the gradient check", "[gradcheck][models]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    for (bool joint : {true, false}) {
      ModelConfig c = tiny(variant);
      c.joint_d = joint;
      c.positional_encoding_d = variant == models::Variant::Transformer;
      nn::Rng rng(7);
      models::Discriminators d(c, rng);
      std::mt19937_64 data_rng(8);
      std::vector<Mat> in = frames(6, 4, data_rng);  // 2 history + 4 frames
      std::vector<models::Window> windows = {{0, 3, Real(0.5)}, {1, 3, Real(0.5)}};
      std::string name = std::string(models::to_string(variant)) + (joint ? " Ds" : " Ds (one-sample)");
      test::check_module(name, d.params(), in, [&](const std::vector<Var>& x) {
        models::Scores s = d.score(models::sequence_features(x), 1, windows);
        return concat_rows({s.frame, s.marginal, s.joint});
      }, 80);
    }
  }
}

TEST_CASE("window draws stay inside the sequence and weigh to one", "[models]") {
  nn::Rng rng(1);
  for (auto mode : {models::WindowMode::Random, models::WindowMode::Grid, models::WindowMode::Full}) {
    ModelConfig c;
    c.windows = mode;
    for (int trial = 0; trial < 50; ++trial) {
      std::vector<models::Window> w = models::draw_windows(c, 45, rng);
      double total = 0;
      for (const auto& x : w) {
        REQUIRE(x.start >= 0);
        REQUIRE(x.length >= std::min(c.min_window, 45));
        REQUIRE(x.start + x.length <= 45);
        total += x.weight;
      }
      REQUIRE(total == Approx(1.0));
    }
  }
  ModelConfig grid;
  grid.windows = models::WindowMode::Grid;
  REQUIRE(models::draw_windows(grid, 40, rng).size() == 18 + 7 + 3 + 1);  // tau 5, 10, 20, 40 at stride tau/2
}

TEST_CASE("start_window begins the first random window at the sequence's start, the others anywhere", "[models]") {
  nn::Rng rng(5);
  ModelConfig c;
  c.start_window = true;
  c.windows_per_step = 3;
  std::set<int> first_lengths, other_starts;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<models::Window> w = models::draw_windows(c, 45, rng);
    REQUIRE(w.size() == 3);
    REQUIRE(w[0].start == 0);
    first_lengths.insert(w[0].length);
    for (std::size_t i = 1; i < w.size(); ++i) {
      REQUIRE(w[i].start + w[i].length <= 45);
      other_starts.insert(w[i].start);
    }
  }
  REQUIRE(first_lengths.size() > 10);  // the first window's length is still drawn
  REQUIRE(other_starts.size() > 10);
  c.windows = models::WindowMode::Grid;
  REQUIRE_THROWS_WITH(c.validate(), Catch::Matchers::Contains("start_window"));
}

TEST_CASE("a burn-in rollout continues the plain rollout and truncates the gradient", "[models]") {
  // The Transformer with an attention window shorter than the rollout also checks that the
  // windowed KV cache (decode) and the windowed tape memory (training) hold the same steps.
  for (int window : {0, 3}) {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    if (window > 0 && variant == models::Variant::Rnn) continue;
    ModelConfig c = tiny(variant);
    c.attention_window = window;
    nn::Rng rng(21);
    auto g = models::make_generator(c, rng);
    std::mt19937_64 data_rng(22);
    std::vector<Mat> in = frames(2, 4, data_rng);
    const int burn_in = 5, horizon = 3;
    std::vector<Mat> plain;
    {
      NoGrad ng;
      models::Rollout r = models::rollout(*g, {tape().constant(in[0]), tape().constant(in[1])},
                                          tape().constant(in[1] - in[0]), burn_in + horizon);
      for (const Var& p : r.positions) plain.push_back(p.val());
    }
    tape().clear();
    g->params().zero_grad();
    Var x0 = tape().variable(in[0]), x1 = tape().variable(in[1]);
    models::Rollout r = models::rollout(*g, {x0, x1}, sub(x1, x0), horizon, burn_in);
    REQUIRE(r.positions.size() == plain.size());
    double worst = 0;
    for (std::size_t t = 0; t < plain.size(); ++t)
      worst = std::max(worst, (r.positions[t].val() - plain[t]).cwiseAbs().maxCoeff());
    INFO(models::to_string(variant) << " window " << window << ": max |burn-in rollout - plain rollout| " << worst);
    CHECK(worst < 1e-12);
    std::vector<Var> graded(r.positions.end() - horizon, r.positions.end());
    REQUIRE_FALSE(r.positions[r.positions.size() - horizon - 1].requires_grad());  // the last burn-in frame
    REQUIRE(graded.back().requires_grad());
    tape().backward(sum_all(mul(concat_rows(graded), concat_rows(graded))));
    // Back-propagation stops at the burn-in: nothing reaches the observed frames, but G's
    // parameters get a gradient from the graded frames.
    CHECK(x0.grad().cwiseAbs().maxCoeff() == 0.0);
    CHECK(x1.grad().cwiseAbs().maxCoeff() == 0.0);
    const double norm = nn::global_grad_norm(g->params());
    CHECK(std::isfinite(norm));
    CHECK(norm > 0);
    tape().clear();
  }
  }
}

TEST_CASE("the windowed Transformer G trains on what it generates", "[models]") {
  // The same rollout on the tape (training path: windowed tape memories) and under NoGrad
  // (generation path: windowed KV caches), 12 frames with a window of 4.
  ModelConfig c = tiny(models::Variant::Transformer);
  c.attention_window = 4;
  nn::Rng rng(23);
  auto g = models::make_generator(c, rng);
  std::mt19937_64 data_rng(24);
  std::vector<Mat> in = frames(2, 4, data_rng);
  auto run = [&](bool grad) {
    std::optional<NoGrad> ng;
    if (!grad) ng.emplace();
    models::Rollout r = models::rollout(*g, {tape().constant(in[0]), tape().constant(in[1])}, tape().constant(in[1] - in[0]), 12);
    std::vector<Mat> out;
    for (const Var& p : r.positions) out.push_back(p.val());
    return out;
  };
  std::vector<Mat> trained = run(true), generated = run(false);
  tape().clear();
  double worst = 0;
  for (std::size_t t = 0; t < trained.size(); ++t) worst = std::max(worst, (trained[t] - generated[t]).cwiseAbs().maxCoeff());
  INFO("max |tape path - KV-cache path| " << worst);
  CHECK(worst < 1e-12);
  // And the window matters: without it the 12th frame differs.
  c.attention_window = 0;
  nn::Rng rng_again(23);
  auto unwindowed = models::make_generator(c, rng_again);
  NoGrad ng;
  models::Rollout r = models::rollout(*unwindowed, {tape().constant(in[0]), tape().constant(in[1])}, tape().constant(in[1] - in[0]), 12);
  CHECK((r.positions.back().val() - generated.back()).cwiseAbs().maxCoeff() > 1e-9);
  tape().clear();
}

TEST_CASE("mean reversion pulls a still generator back to the reference", "[models]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    ModelConfig c = tiny(variant);
    c.mean_reversion = 0.25;
    nn::Rng rng(31);
    auto g = models::make_generator(c, rng);
    // Zero every output layer (the head's last Linear): G predicts velocity 0, so the only
    // motion left is the pull x_t = x_{t-1} - k (x_{t-1} - x_0).
    for (const auto& p : g->params().params())
      if (p.name.find("head.") != std::string::npos) g->params().find(p.name).value().setZero();
    std::mt19937_64 data_rng(32);
    std::vector<Mat> in = frames(2, 2, data_rng);
    NoGrad ng;
    models::Rollout r = models::rollout(*g, {tape().constant(in[0]), tape().constant(in[1])}, tape().constant(in[1] - in[0]), 3);
    Mat expected = in[1];
    for (int t = 2; t < 5; ++t) {
      expected = expected - 0.25 * (expected - in[0]);
      INFO(models::to_string(variant) << " frame " << t);
      CHECK((r.positions[t].val() - expected).cwiseAbs().maxCoeff() < 1e-12);
    }
    tape().clear();
  }
}

TEST_CASE("the pair wiring: the partner changes the output unless G is one-sample", "[models]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    for (bool pair_g : {true, false}) {
      ModelConfig c = tiny(variant);
      c.pair_g = pair_g;
      nn::Rng rng(11);
      auto g = models::make_generator(c, rng);
      std::mt19937_64 data_rng(12);
      Mat x = frames(1, 2, data_rng)[0];
      auto first_member = [&](const Mat& batch) {
        NoGrad ng;
        TapeScope scope;
        Var zero = tape().constant(Mat::Zero(2, 136));
        models::Rollout r = models::rollout(*g, {tape().constant(batch)}, zero, 5);
        return Mat(r.positions.back().val().row(0));
      };
      Mat a = first_member(x);
      Mat other = x;
      other.row(1) = frames(1, 1, data_rng)[0];  // a different partner
      Mat b = first_member(other);
      INFO(models::to_string(variant) << " pair_g=" << pair_g << " |diff| " << (a - b).cwiseAbs().maxCoeff());
      if (pair_g)
        CHECK((a - b).cwiseAbs().maxCoeff() > 1e-9);
      else
        CHECK((a - b).cwiseAbs().maxCoeff() == 0.0);
    }
  }
}

TEST_CASE("the noise input: samples of one reference differ from the first frame, a seed repeats them", "[models]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    ModelConfig c = tiny(variant);
    c.pair_g = false;  // rows independent, so a share of the batch can be run alone
    c.noise_dim = 3;
    nn::Rng rng(13);
    auto g = models::make_generator(c, rng);
    std::mt19937_64 data_rng(14);
    Mat one = frames(1, 1, data_rng)[0];
    Mat x(4, 136);
    for (int r = 0; r < 4; ++r) x.row(r) = one;  // one reference, four samples
    auto first_frames = [&](const Mat& batch, std::uint64_t seed, Index first, Index total) {
      NoGrad ng;
      TapeScope scope;
      g->seed_step_noise(seed, first, total);
      models::Rollout r = models::rollout(*g, {tape().constant(batch)}, tape().constant(Mat::Zero(batch.rows(), 136)), 3);
      return Mat(r.positions[1].val());
    };
    INFO(models::to_string(variant));
    const Mat a = first_frames(x, 7, 0, 0);
    CHECK((a.row(0) - a.row(1)).cwiseAbs().maxCoeff() > 1e-6);  // the first generated frame already differs
    CHECK((first_frames(x, 7, 0, 0) - a).cwiseAbs().maxCoeff() == 0.0);
    CHECK((first_frames(x, 8, 0, 0) - a).cwiseAbs().maxCoeff() > 1e-6);
    // Rows 2..3 run alone as the share [2, 4) of the batch: the same noise as in the whole batch
    // (up to float32 rounding of products over fewer rows; another draw moves them by 1e-3).
    CHECK((first_frames(x.bottomRows(2), 7, 2, 4) - a.bottomRows(2)).cwiseAbs().maxCoeff() < 1e-6);
    CHECK((first_frames(x.bottomRows(2), 7, 0, 4) - a.bottomRows(2)).cwiseAbs().maxCoeff() > 1e-5);
    REQUIRE_THROWS(first_frames(x.bottomRows(2), 7, 3, 4));  // rows 3..4 of a draw of 4
    c.noise_dim = 0;
    nn::Rng rng0(13);
    g = models::make_generator(c, rng0);
    const Mat still = first_frames(x, 7, 0, 0);
    CHECK((still.row(0) - still.row(1)).cwiseAbs().maxCoeff() == 0.0);  // without noise G is deterministic
    CHECK((first_frames(x, 8, 0, 0) - still).cwiseAbs().maxCoeff() == 0.0);
  }
}

TEST_CASE("L2 alone drives one sequence's error near zero", "[models]") {
  ModelConfig c = tiny(models::Variant::Rnn);
  c.hidden = 16;
  nn::Rng rng(13);
  auto g = models::make_generator(c, rng);
  nn::Adam adam(g->params(), {3e-3, 0.9, 0.999, 1e-8});
  std::mt19937_64 data_rng(14);
  // One target sequence with real-looking motion: a face drifting and nodding.
  std::vector<Mat> target = frames(1, 2, data_rng);
  for (int t = 1; t < 7; ++t) target.push_back(target.back().array() + 0.01 * std::sin(0.7 * t));
  double first = 0, last = 0;
  for (int step = 0; step < 400; ++step) {
    tape().clear();
    g->params().zero_grad();
    std::vector<Var> obs = {tape().constant(target[0])};
    models::Rollout r = models::rollout(*g, obs, tape().constant(Mat::Zero(2, 136)), 6);
    std::vector<Var> real;
    for (int t = 1; t < 7; ++t) real.push_back(tape().constant(target[t]));
    std::vector<Var> fake(r.positions.begin() + 1, r.positions.end());
    Var loss = mse(concat_rows(fake), concat_rows(real));
    tape().backward(loss);
    adam.step();
    (step == 0 ? first : last) = loss.val()(0, 0);
  }
  tape().clear();
  INFO("L2 from " << first << " to " << last);
  CHECK(last < 1e-3 * first);
}

TEST_CASE("velocity modes: G moves only along the measured directions, which stay fixed", "[models]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    ModelConfig c = tiny(variant);
    c.spectral_norm_d = true;
    c.velocity_modes = 4;
    models::Trainer trainer(c, suhmo::testing::tiny_training_config(), suhmo::testing::tiny_tracks());
    const Mat basis = trainer.generator().params().find("velocity_basis").value();
    REQUIRE(basis.rows() == 136);
    REQUIRE(basis.cols() == 4);
    CHECK((basis.transpose() * basis - Mat::Identity(4, 4)).cwiseAbs().maxCoeff() < 1e-9);  // orthonormal
    for (int i = 0; i < 5; ++i) REQUIRE(trainer.step().finite());
    // Training leaves the basis alone: it is data, not a weight.
    CHECK((trainer.generator().params().find("velocity_basis").value() - basis).cwiseAbs().maxCoeff() == 0.0);
    // Every generated velocity lies in the span of the basis.
    std::mt19937_64 data_rng(41);
    std::vector<Mat> in = frames(2, 2, data_rng);
    NoGrad ng;
    models::Rollout r = models::rollout(trainer.generator(), {tape().constant(in[0]), tape().constant(in[1])},
                                        tape().constant(in[1] - in[0]), 4);
    const Mat projector = Mat::Identity(136, 136) - basis * basis.transpose();
    double off_span = 0, on_span = 0;
    for (int t = 2; t < 6; ++t) {
      const Mat v = r.positions[t].val() - r.positions[t - 1].val();
      off_span = std::max(off_span, (v * projector).cwiseAbs().maxCoeff());
      on_span = std::max(on_span, v.cwiseAbs().maxCoeff());
    }
    INFO(models::to_string(variant) << ": largest velocity " << on_span << ", largest part outside the modes " << off_span);
    CHECK(on_span > 0);
    CHECK(off_span < 1e-12 + 1e-9 * on_span);
    tape().clear();
  }
}

TEST_CASE("a tiny end-to-end run trains with finite losses and generates the right shape", "[models]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    ModelConfig c = tiny(variant);
    c.spectral_norm_d = true;
    c.pred_len = 8;
    models::Trainer trainer(c, suhmo::testing::tiny_training_config(), suhmo::testing::tiny_tracks());
    for (int i = 0; i < 30; ++i) {
      models::StepStats s = trainer.step();
      REQUIRE(s.finite());
    }
    Eigen::RowVectorXd reference = suhmo::testing::tiny_tracks()[0].frames.row(0);
    models::AnimatorOptions o;
    o.samples = 3;
    std::vector<TrackMatrix> seqs = models::animate(trainer.generator(), reference, 50, o);
    REQUIRE(seqs.size() == 3);
    for (const TrackMatrix& s : seqs) {
      REQUIRE(s.rows() == 51);
      REQUIRE(s.cols() == 136);
      REQUIRE(s.allFinite());
      REQUIRE((s.row(0) - reference).cwiseAbs().maxCoeff() == 0.0);
    }
  }
}

TEST_CASE("a resumed run gives the same losses as an uninterrupted one", "[models]") {
  ModelConfig c = tiny(models::Variant::Rnn);
  c.spectral_norm_d = true;  // its u vectors are state that must survive the checkpoint
  c.noise_dim = 2;           // drawn from a seed of the iteration: the same after the resume
  for (int burn_in : {0, 6}) {
    models::TrainConfig training = suhmo::testing::tiny_training_config();
    training.burn_in = burn_in;
    std::vector<double> straight, resumed;
    {
      models::Trainer t(c, training, suhmo::testing::tiny_tracks());
      for (int i = 0; i < 6; ++i) straight.push_back(t.step().g_loss);
    }
    std::string bytes;
    {
      models::Trainer t(c, training, suhmo::testing::tiny_tracks());
      for (int i = 0; i < 3; ++i) resumed.push_back(t.step().g_loss);
      bytes = nn::serialize_checkpoint(t.checkpoint());
    }
    models::Trainer t(c, training, suhmo::testing::tiny_tracks());
    t.restore(nn::parse_checkpoint(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), "memory"));
    REQUIRE(t.iteration() == 3);
    for (int i = 0; i < 3; ++i) resumed.push_back(t.step().g_loss);
    INFO("burn_in " << burn_in);
    for (std::size_t i = 0; i < straight.size(); ++i) CHECK(resumed[i] == straight[i]);
  }
}

TEST_CASE("training with a burn-in stays finite and uses it in about its share of steps", "[models]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    ModelConfig c = tiny(variant);
    c.spectral_norm_d = true;
    models::TrainConfig training = suhmo::testing::tiny_training_config();
    training.burn_in = 12;
    training.burn_in_share = 0.5;
    models::Trainer trainer(c, training, suhmo::testing::tiny_tracks());
    int with_burn_in = 0;
    for (int i = 0; i < 40; ++i) {
      models::StepStats s = trainer.step();
      REQUIRE(s.finite());
      REQUIRE(s.burn_in >= 0);
      REQUIRE(s.burn_in <= 12);
      if (s.burn_in > 0) {
        ++with_burn_in;
        CHECK(s.burn_in >= 2);
        CHECK(s.g_l2 == 0.0);  // no real continuation that far out
      }
    }
    INFO(models::to_string(variant) << ": " << with_burn_in << " of 40 G steps had a burn-in");
    CHECK(with_burn_in >= 8);
    CHECK(with_burn_in <= 32);
  }
}

TEST_CASE("start at rest changes only the first frame's velocity G is given", "[models]") {
  // On moving tracks G given velocity 0 computes other losses than G given the real velocity;
  // on still tracks, whose real velocity is 0 anyway, the two runs are the same to the bit.
  std::vector<Track> moving = suhmo::testing::tiny_tracks();
  std::vector<Track> still = moving;
  for (Track& t : still) t.frames = t.frames.row(0).replicate(t.frames.rows(), 1);
  auto first_losses = [](const std::vector<Track>& tracks, bool at_rest) {
    models::TrainConfig training = suhmo::testing::tiny_training_config();
    training.start_at_rest = at_rest;
    models::Trainer trainer(tiny(models::Variant::Rnn), training, tracks);
    std::vector<double> losses;
    for (int i = 0; i < 3; ++i) {
      const models::StepStats s = trainer.step();
      losses.push_back(s.g_loss), losses.push_back(s.d_loss);
    }
    return losses;
  };
  CHECK(first_losses(moving, true) != first_losses(moving, false));
  CHECK(first_losses(still, true) == first_losses(still, false));
}

TEST_CASE("velocity moment matching: zero on the data's own moments, a bias costs, the gradient checks", "[gradcheck][models]") {
  std::mt19937_64 rng(17);
  Mat directions = Eigen::HouseholderQR<Mat>(test::randn(136, 136, rng)).householderQ() * Mat::Identity(136, 5);
  Mat real = test::randn(30, 136, rng, 0.01);
  real.rowwise() -= real.colwise().mean();  // no drift: the data's mean velocity is zero
  const Mat moments = (real * directions).array().square().colwise().mean().matrix();
  auto loss = [&](const Mat& fake) {
    Var l = losses::velocity_moment_matching(tape().constant(fake), directions, moments);
    const double value = l.val()(0, 0);
    tape().clear();
    return value;
  };
  CHECK(loss(real) < 1e-24);
  CHECK(loss(-real) < 1e-24);  // the direction of motion is free, as long as it has no bias
  // A steady drift along the first direction (0.3 of that mode's r.m.s. every frame) costs about
  // 0.09 / K through the mean, plus what it adds to the second moment.
  Mat drifting = real;
  drifting.rowwise() += 0.3 * std::sqrt(moments(0, 0)) * directions.col(0).transpose();
  const double drift = loss(drifting);
  INFO("drift " << drift);
  CHECK(drift > 0.09 / 5);
  CHECK(drift < 0.2);
  // Half the speed costs what twice the speed costs, as the term is a squared log ratio (up to
  // the 1% offset, which makes the slow side a little cheaper).
  const double slow = loss(real * 0.5), fast = loss(real * 2.0);
  INFO("half speed " << slow << ", double speed " << fast);
  CHECK(slow > 0.3);
  CHECK(fast > 0.3);
  CHECK(std::abs(slow - fast) < 0.1 * fast);
  // A still generator (zero velocity) is finite thanks to the offset, and costs the most.
  const double still = loss(Mat::Zero(30, 136));
  CHECK(std::isfinite(still));
  CHECK(still > slow);
  REQUIRE_GRADCHECK(
      "velocity_moment_matching",
      [&](const std::vector<Var>& in) {
        return losses::velocity_moment_matching(losses::stacked_velocities({in[0], in[1], in[2]}), directions, moments);
      },
      {test::randn(4, 136, rng, 0.02), test::randn(4, 136, rng, 0.02), test::randn(4, 136, rng, 0.02)});
}

TEST_CASE("batch-mean displacement: free for offsets that cancel, a shared offset costs its size, the gradient checks", "[gradcheck][models]") {
  std::mt19937_64 rng(23);
  Mat directions = Eigen::HouseholderQR<Mat>(test::randn(136, 136, rng)).householderQ() * Mat::Identity(136, 4);
  Mat moments(1, 4);
  moments << Real(4e-4), Real(1e-4), Real(9e-6), Real(1e-6);
  auto loss = [&](const Mat& displacements) {
    Var l = losses::displacement_mean_matching(tape().constant(displacements), directions, moments);
    const double value = l.val()(0, 0);
    tape().clear();
    return value;
  };
  // Samples displaced in opposite directions, in any size: no shared offset, no cost.
  Mat apart = test::randn(10, 136, rng, 0.05);
  Mat both(20, 136);
  both << apart, -apart;
  CHECK(loss(both) < 1e-20);
  // Every sample moved by 0.5 RMS along the second direction (plus the cancelling part): the
  // mean is 0.5 sqrt(s_2) there, so L = 0.25 / K.
  both.rowwise() += Real(0.5 * std::sqrt(moments(0, 1))) * directions.col(1).transpose();
  CHECK(std::abs(loss(both) - 0.25 / 4) < 2e-3 * (0.25 / 4));
  REQUIRE_GRADCHECK(
      "displacement_mean_matching",
      [&](const std::vector<Var>& in) { return losses::displacement_mean_matching(ad::sub(in[0], in[1]), directions, moments); },
      {test::randn(6, 136, rng, 0.02), test::randn(6, 136, rng, 0.02)});
}

TEST_CASE("the travel term: displacements over a lag, their gradient, and a trainer that applies it", "[gradcheck][models]") {
  std::mt19937_64 rng(19);
  std::vector<Mat> x;
  for (int t = 0; t < 6; ++t) x.push_back(test::randn(2, 136, rng, 0.02));
  {
    std::vector<Var> positions;
    for (const Mat& m : x) positions.push_back(tape().constant(m));
    const Mat lagged = losses::stacked_displacements(positions, 3).val();
    REQUIRE(lagged.rows() == 3 * 2);
    for (int t = 3; t < 6; ++t) CHECK((lagged.middleRows(2 * (t - 3), 2) - (x[t] - x[t - 3])).cwiseAbs().maxCoeff() == 0.0);
    CHECK((losses::stacked_displacements(positions, 1).val() - losses::stacked_velocities(positions).val()).cwiseAbs().maxCoeff() == 0.0);
    REQUIRE_THROWS(losses::stacked_displacements(positions, 6));
    tape().clear();
  }
  Mat directions = Eigen::HouseholderQR<Mat>(test::randn(136, 136, rng)).householderQ() * Mat::Identity(136, 4);
  const Mat moments = Mat::Constant(1, 4, 4e-4);
  REQUIRE_GRADCHECK(
      "velocity_moment_matching of stacked_displacements (lag 2)",
      [&](const std::vector<Var>& in) {
        return losses::velocity_moment_matching(losses::stacked_displacements({in[0], in[1], in[2], in[3]}, 2), directions, moments);
      },
      {x[0], x[1], x[2], x[3]});
  // Part of G's loss, reported in the step's statistics; a lag beyond the generated frames is refused.
  auto first_step = [](double lambda_travel, int lag) {
    models::TrainConfig training = suhmo::testing::tiny_training_config();
    training.lambda_travel = lambda_travel;
    training.travel_lag = lag;
    models::Trainer trainer(tiny(models::Variant::Rnn), training, suhmo::testing::tiny_tracks());
    return trainer.step();
  };
  const models::StepStats with = first_step(1.0, 3), without = first_step(0.0, 3);
  CHECK(with.g_travel > 0.0);  // an untrained G starts almost still
  CHECK(without.g_travel == 0.0);
  CHECK(with.g_loss == Approx(without.g_loss + with.g_travel).epsilon(1e-4));
  REQUIRE_THROWS_WITH(first_step(1.0, 5), Catch::Matchers::Contains("travel_lag"));  // tiny pred_len is 4
}

TEST_CASE("the continuation spread term: its value, its gradient, and a trainer that applies it", "[gradcheck][models]") {
  std::mt19937_64 rng(23);
  const Mat directions = Eigen::HouseholderQR<Mat>(test::randn(136, 136, rng)).householderQ() * Mat::Identity(136, 4);
  const Mat moments = Mat::Constant(1, 4, 4e-4);
  auto loss = [&](const Mat& differences) {
    const double v = losses::continuation_spread_shortfall(tape().constant(differences), directions, moments).val()(0, 0);
    tape().clear();
    return v;
  };
  // Identical rollouts: every direction falls short by log((s + e) / e) = log 101.
  CHECK(loss(Mat::Zero(6, 136)) == Approx(std::log(101.0)).epsilon(1e-4));
  // Differences of twice the target's r.m.s. along every direction cost nothing (a one-sided hinge).
  Mat wide = Mat::Zero(6, 136);
  for (int k = 0; k < 4; ++k) wide.rowwise() += Real(2 * std::sqrt(moments(0, k))) * directions.col(k).transpose();
  CHECK(loss(wide) == 0.0);
  // Half the target's second moment along one direction, the target along the others: log(1.01 / 0.51) / K.
  Mat half = Mat::Zero(6, 136);
  for (int k = 0; k < 4; ++k)
    half.rowwise() += Real(std::sqrt(moments(0, k) * (k == 0 ? 0.5 : 1.0))) * directions.col(k).transpose();
  CHECK(loss(half) == Approx(std::log(1.01 / 0.51) / 4).epsilon(1e-3));
  REQUIRE_GRADCHECK(
      "continuation_spread_shortfall",
      [&](const std::vector<Var>& in) { return losses::continuation_spread_shortfall(ad::sub(in[0], in[1]), directions, moments); },
      {test::randn(6, 136, rng, 0.005), test::randn(6, 136, rng, 0.005)});
  // Part of G's loss (a second rollout with other noise), reported in the step's statistics; refused without noise.
  auto first_step = [](double lambda_spread, int noise_dim) {
    models::TrainConfig training = suhmo::testing::tiny_training_config();
    training.lambda_spread = lambda_spread;
    ModelConfig c = tiny(models::Variant::Rnn);
    c.noise_dim = noise_dim;
    models::Trainer trainer(c, training, suhmo::testing::tiny_tracks());
    return trainer.step();
  };
  const models::StepStats with = first_step(2.0, 4), without = first_step(0.0, 4);
  CHECK(with.g_spread > 0.0);  // an untrained G barely uses its noise
  CHECK(without.g_spread == 0.0);
  CHECK(with.g_loss == Approx(without.g_loss + 2.0 * with.g_spread).epsilon(1e-4));
  REQUIRE_THROWS_WITH(first_step(1.0, 0), Catch::Matchers::Contains("lambda_spread"));
}

TEST_CASE("training with velocity moment matching stays finite and reports the term", "[models]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    for (int modes : {0, 4}) {
      ModelConfig c = tiny(variant);
      c.spectral_norm_d = true;
      c.velocity_modes = modes;
      models::TrainConfig training = suhmo::testing::tiny_training_config();
      training.lambda_speed = 0.1;
      training.lambda_offset = modes == 4 ? 0.5 : 0.0;  // the batch-mean displacement term too
      training.burn_in = 6;
      models::Trainer trainer(c, training, suhmo::testing::tiny_tracks());
      double total = 0;
      for (int i = 0; i < 10; ++i) {
        models::StepStats s = trainer.step();
        REQUIRE(s.finite());
        CHECK(s.g_speed >= 0.0);
        total += s.g_speed;
      }
      INFO(models::to_string(variant) << ", " << modes << " modes");
      CHECK(total > 0.0);  // an untrained G starts almost still: far from the data's moments
    }
  }
  // The batch-mean displacement term is part of G's loss: the same first step without it differs.
  auto first_g_loss = [](double lambda_offset) {
    models::TrainConfig training = suhmo::testing::tiny_training_config();
    training.lambda_offset = lambda_offset;
    models::Trainer trainer(tiny(models::Variant::Rnn), training, suhmo::testing::tiny_tracks());
    return trainer.step().g_loss;
  };
  CHECK(first_g_loss(1.0) > first_g_loss(0.0));
}

TEST_CASE("the weight average of G follows its recurrence, is checkpointed and is what generation loads", "[models]") {
  ModelConfig c = tiny(models::Variant::Rnn);
  models::TrainConfig training = suhmo::testing::tiny_training_config();
  training.ema_decay = 0.75;
  models::Trainer trainer(c, training, suhmo::testing::tiny_tracks());
  models::Trainer plain(c, suhmo::testing::tiny_training_config(), suhmo::testing::tiny_tracks());
  auto weights = [](models::Generator& g) {
    return Eigen::Map<const Eigen::Matrix<Real, Eigen::Dynamic, 1>>(g.params().values(), static_cast<Index>(g.params().size())).eval();
  };
  Eigen::Matrix<Real, Eigen::Dynamic, 1> expected = weights(trainer.generator());
  CHECK((weights(trainer.averaged_generator()) - expected).cwiseAbs().maxCoeff() == 0);
  for (int i = 0; i < 4; ++i) {
    REQUIRE(trainer.step().finite());
    expected = Real(0.75) * expected + Real(0.25) * weights(trainer.generator());
    plain.step();
  }
  CHECK((weights(trainer.averaged_generator()) - expected).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((weights(trainer.averaged_generator()) - weights(trainer.generator())).cwiseAbs().maxCoeff() > 0);
  // The average does not change training: the raw G is the one without an average.
  CHECK((weights(trainer.generator()) - weights(plain.generator())).cwiseAbs().maxCoeff() == 0);

  const std::string file = (suhmo::test::temp_dir("ema") / "ema.bin").string();
  nn::save_checkpoint(file, trainer.checkpoint());
  models::LoadedGenerator loaded = models::load_generator(file);
  CHECK(loaded.averaged);
  CHECK((weights(*loaded.generator) - weights(trainer.averaged_generator())).cwiseAbs().maxCoeff() == 0);
  nn::save_checkpoint(file, plain.checkpoint());
  CHECK_FALSE(models::load_generator(file).averaged);

  // Resume: the average continues exactly.
  nn::save_checkpoint(file, trainer.checkpoint());
  models::Trainer resumed(c, training, suhmo::testing::tiny_tracks());
  resumed.restore(nn::load_checkpoint(file));
  for (int i = 0; i < 2; ++i) {
    trainer.step();
    resumed.step();
  }
  CHECK((weights(resumed.averaged_generator()) - weights(trainer.averaged_generator())).cwiseAbs().maxCoeff() == 0);
  std::filesystem::remove(file);
}

TEST_CASE("d_steps takes that many D steps before every G step", "[models]") {
  ModelConfig c = tiny(models::Variant::Rnn);
  auto weights = [](ad::ParamStore& store) {
    return Eigen::Map<const Eigen::Matrix<Real, Eigen::Dynamic, 1>>(store.values(), static_cast<Index>(store.size())).eval();
  };
  auto adam_steps = [](const nn::Checkpoint& k, const char* store) { return k.store(store).adam_step; };
  models::TrainConfig training = suhmo::testing::tiny_training_config();
  models::Trainer one(c, training, suhmo::testing::tiny_tracks());
  training.d_steps = 3;
  models::Trainer three(c, training, suhmo::testing::tiny_tracks());
  for (int i = 0; i < 2; ++i) {
    REQUIRE(one.step().finite());
    REQUIRE(three.step().finite());
  }
  CHECK(adam_steps(one.checkpoint(), "discriminators") == 2);
  CHECK(adam_steps(one.checkpoint(), "generator") == 2);
  CHECK(adam_steps(three.checkpoint(), "discriminators") == 6);
  CHECK(adam_steps(three.checkpoint(), "generator") == 2);
  CHECK(three.iteration() == 2);
  // The extra D steps move D (and so G's next gradient), not only the step count.
  CHECK((weights(three.discriminators().params()) - weights(one.discriminators().params())).cwiseAbs().maxCoeff() > 0);
  CHECK((weights(three.generator().params()) - weights(one.generator().params())).cwiseAbs().maxCoeff() > 0);
  // The L2-only baseline has no D to step.
  ModelConfig l2 = c;
  l2.adversarial = false;
  CHECK_THROWS_AS(models::Trainer(l2, training, suhmo::testing::tiny_tracks()), models::SettingError);
}

TEST_CASE("a checkpoint of another configuration is refused", "[models]") {
  ModelConfig c = tiny(models::Variant::Rnn);
  models::Trainer a(c, suhmo::testing::tiny_training_config(), suhmo::testing::tiny_tracks());
  c.hidden = 8;
  models::Trainer b(c, suhmo::testing::tiny_training_config(), suhmo::testing::tiny_tracks());
  REQUIRE_THROWS_WITH(b.restore(a.checkpoint()), Catch::Contains("another configuration"));
}

TEST_CASE("model configurations round-trip and reject bad values", "[models]") {
  ModelConfig c;
  c.variant = models::Variant::Transformer;
  c.windows = models::WindowMode::Grid;
  c.joint_d = false;
  REQUIRE(ModelConfig::parse(c.to_text()).to_text() == c.to_text());
  REQUIRE(ModelConfig::parse(c.to_text()).discriminator_variant() == models::Variant::Transformer);
  c.d_variant = models::Variant::Rnn;  // a Transformer G judged by LSTM discriminators
  c.mean_reversion = 0.02;
  c.anchor_input = true;
  c.velocity_modes = 12;
  REQUIRE(ModelConfig::parse(c.to_text()).to_text() == c.to_text());
  REQUIRE(ModelConfig::parse(c.to_text()).discriminator_variant() == models::Variant::Rnn);
  {
    nn::Rng rng(1);
    models::Discriminators d(ModelConfig::parse(c.to_text()), rng);
    bool has_lstm = false;
    for (const auto& p : d.params().params()) has_lstm = has_lstm || p.name.find("lstm") != std::string::npos;
    CHECK(has_lstm);
  }
  REQUIRE_THROWS_WITH(ModelConfig::parse("variant=cnn\n"), Catch::Contains("variant"));
  c.hidden = 0;
  REQUIRE_THROWS_WITH(c.validate(), Catch::Contains("hidden"));
  models::TrainConfig t;
  t.burn_in = 300;
  t.burn_in_share = 0.25;
  REQUIRE(models::TrainConfig::parse(t.to_text()).to_text() == t.to_text());
  t.burn_in = 1;
  REQUIRE_THROWS_WITH(t.validate(), Catch::Contains("burn_in"));
  t.burn_in = 300;
  t.burn_in_share = 1.5;
  REQUIRE_THROWS_WITH(t.validate(), Catch::Contains("burn_in_share"));
  t.burn_in_share = 0.5;
  t.batch = 3;
  REQUIRE_THROWS_WITH(t.validate(), Catch::Contains("even"));
}
