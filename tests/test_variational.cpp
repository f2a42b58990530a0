// The variational baselines (ACTOR, HiT-DVAE) and their ops: the Gaussian ops' values, gradient
// checks of both models on tiny sizes, an over-fitting run per model, resume == uninterrupted,
// generation beyond the training window, and the settings they refuse.
#include <cmath>

#include "autograd/ops.hpp"
#include "models/actor.hpp"
#include "models/animator.hpp"
#include "models/vae_trainer.hpp"
#include "nn/checkpoint.hpp"
#include "nn/transformer_layer.hpp"
#include "tests/module_check.hpp"
#include "tests/tiny_model.hpp"

using namespace suhmo;
using namespace suhmo::ad;
using models::ModelConfig;

namespace {

ModelConfig tiny_vae(models::Variant v) {
  ModelConfig c = suhmo::testing::tiny_model_config(v);
  c.latent = 3;
  c.vae_layers = 2;
  c.velocity_scale = 10;
  return c;
}


/// A window of 2 history frames, the reference and `frames` frames (B,136) near a face.
std::vector<Mat> window(int frames, int batch, std::mt19937_64& rng) {
  std::vector<Mat> w;
  Mat base = test::uniform(batch, 136, rng, 0.3, 0.7);
  for (int t = 0; t < frames + 3; ++t) w.push_back(base + test::randn(batch, 136, rng, 0.01));
  return w;
}

}  // namespace

TEST_CASE("gaussian_sample and the KL ops take their closed-form values", "[ops][variational]") {
  tape().clear();
  Mat mu(1, 2), lv(1, 2), eps(1, 2);
  mu << 1.0, -0.5;
  lv << std::log(4.0), 0.0;
  eps << 0.5, 2.0;
  Var z = gaussian_sample(tape().constant(mu), tape().constant(lv), tape().constant(eps));
  CHECK(z.val()(0, 0) == Approx(1.0 + 2.0 * 0.5));
  CHECK(z.val()(0, 1) == Approx(-0.5 + 1.0 * 2.0));
  // KL(N(mu, e^lv) || N(0,1)) = (e^lv + mu^2 - 1 - lv) / 2 summed: (4 + 1 - 1 - ln 4)/2 + (1 + 0.25 - 1)/2.
  Var kl0 = kl_standard_normal(tape().constant(mu), tape().constant(lv));
  CHECK(kl0.val()(0, 0) == Approx((4.0 - std::log(4.0)) / 2 + 0.125));
  // KL(N(1, 1) || N(0, 4)) = (ln 4 - 0 + (1 + 1) / 4 - 1) / 2.
  Mat a(1, 1), b(1, 1), c(1, 1), d(1, 1);
  a << 1.0;
  b << 0.0;
  c << 0.0;
  d << std::log(4.0);
  Var kl = kl_diag_gaussians(tape().constant(a), tape().constant(b), tape().constant(c), tape().constant(d));
  CHECK(kl.val()(0, 0) == Approx((std::log(4.0) + 0.5 - 1.0) / 2));
  // Rows are averaged: two copies of the same row give the one-row value.
  Mat mu2(2, 2), lv2(2, 2);
  mu2 << mu, mu;
  lv2 << lv, lv;
  CHECK(kl_standard_normal(tape().constant(mu2), tape().constant(lv2)).val()(0, 0) == Approx(kl0.val()(0, 0)));
  tape().clear();
}

TEST_CASE("the KL is zero, with zero gradient, when the posterior equals the prior", "[ops][variational]") {
  std::mt19937_64 rng(4);
  const Mat mu = test::randn(3, 5, rng), lv = test::randn(3, 5, rng);
  tape().clear();
  Var mq = tape().variable(mu), lq = tape().variable(lv), mp = tape().variable(mu), lp = tape().variable(lv);
  Var kl = kl_diag_gaussians(mq, lq, mp, lp);
  CHECK(std::abs(kl.val()(0, 0)) < 1e-12);
  tape().backward(kl);
  for (Var v : {mq, lq, mp, lp}) CHECK(v.grad().cwiseAbs().maxCoeff() < 1e-12);
  tape().clear();
  Var k0 = kl_standard_normal(tape().variable(Mat::Zero(3, 5)), tape().variable(Mat::Zero(3, 5)));
  CHECK(k0.val()(0, 0) == 0.0);
  tape().clear();
}

TEST_CASE("a Transformer decoder layer passes the gradient check", "[gradcheck][variational]") {
  for (bool cross : {false, true}) {
    ad::ParamStore store;
    nn::Rng rng(2);
    nn::TransformerLayer layer(store, "layer", 4, 6, cross, rng);
    std::mt19937_64 data_rng(3);
    std::vector<Mat> in{test::randn(6, 4, data_rng)};  // 2 sequences of 3 steps
    if (cross) in.push_back(test::randn(4, 4, data_rng));  // 2 memory tokens each
    test::check_module(cross ? "decoder layer" : "encoder layer (causal)", store, in, [&](const std::vector<Var>& x) {
      return cross ? layer(x[0], 2, false, x[1]) : layer(x[0], 2, true);
    });
  }
}

TEST_CASE("both variational models pass the gradient check", "[gradcheck][variational]") {
  for (auto variant : {models::Variant::Actor, models::Variant::HitDvae}) {
    ModelConfig c = tiny_vae(variant);
    nn::Rng rng(3);
    auto g = models::make_generator(c, rng);
    auto& vae = dynamic_cast<models::VariationalGenerator&>(*g);
    std::mt19937_64 data_rng(5);
    std::vector<Mat> in = window(c.pred_len, 2, data_rng);
    test::check_module(models::to_string(variant), g->params(), in, [&](const std::vector<Var>& x) {
      nn::Rng noise(11);  // the same noise on every evaluation
      models::VariationalGenerator::Reconstruction r = vae.reconstruct(x, &noise);
      Var frames = concat_rows(r.frames);
      return concat_cols({reshape(frames, 1, frames.size()), r.kl});
    }, 250);
  }
}

TEST_CASE("without noise a reconstruction takes every latent at its posterior mean", "[variational]") {
  for (auto variant : {models::Variant::Actor, models::Variant::HitDvae}) {
    INFO(models::to_string(variant));
    tape().clear();
    ModelConfig c = tiny_vae(variant);
    nn::Rng rng(3);
    auto g = models::make_generator(c, rng);
    auto& vae = dynamic_cast<models::VariationalGenerator&>(*g);
    std::mt19937_64 data_rng(5);
    std::vector<Var> w;
    for (const Mat& m : window(c.pred_len, 2, data_rng)) w.push_back(tape().constant(m));
    NoGrad no_grad;
    const Mat at_mean = concat_rows(vae.reconstruct(w, nullptr).frames).val();
    if (variant == models::Variant::Actor) {
      // ACTOR's one latent: the decoder given z = μ of the encoder.
      auto& actor = dynamic_cast<models::ActorGenerator&>(vae);
      CHECK(actor.decode(actor.last_mu(), w[2]).val() == at_mean);
    }
    CHECK(concat_rows(vae.reconstruct(w, nullptr).frames).val() == at_mean);  // deterministic
    nn::Rng noise(11);
    CHECK(concat_rows(vae.reconstruct(w, &noise).frames).val() != at_mean);  // a sample differs
    tape().clear();
  }
}

TEST_CASE("each variational model over-fits four sequences", "[variational]") {
  // One fixed batch of 4 windows, 10000 Adam steps with the learning rate decaying from 3e-3 to
  // 3e-5 (cosine), KL weight at its default: the reconstruction must fall below 1e-3 of where it
  // started, both at the posterior mean (z = μ, no sampling noise) and in the last training step
  // (sampled z). ACTOR sits near 1e-3 for its first ~4000-6000 steps before it falls (measured over
  // 6 seeds of data and noise: all below 2e-7 by the end); HiT-DVAE falls steadily (below 7e-7).
  const int steps = 10000;
  const double lr = 3e-3, final_lr_share = 0.01;
  for (auto variant : {models::Variant::Actor, models::Variant::HitDvae}) {
    ModelConfig c = tiny_vae(variant);
    c.embed = 16;
    c.hidden = 32;
    c.latent = 4;
    c.vae_layers = 1;
    REQUIRE(c.kl_weight == ModelConfig().kl_weight);
    models::TrainConfig t = suhmo::testing::tiny_training_config();
    t.lr_g = lr;
    t.beta1 = 0.9;
    models::VaeTrainer trainer(c, t, suhmo::testing::tiny_tracks());
    std::mt19937_64 data_rng(5);
    const std::vector<Mat> fixed = window(trainer.model_config().pred_len, 4, data_rng);
    auto on_tape = [&] {
      std::vector<Var> w;
      for (const Mat& m : fixed) w.push_back(tape().constant(m));
      return w;
    };
    auto reconstruction_at_mean = [&] {
      tape().clear();
      NoGrad no_grad;
      return trainer.loss(on_tape(), nullptr).reconstruction.val()(0, 0);
    };
    nn::Adam adam(trainer.model().params(), nn::AdamOptions{t.lr_g, t.beta1, t.beta2, 1e-8});
    nn::Rng noise(1);
    const double first_at_mean = reconstruction_at_mean();
    double first = 0, last = 0;
    for (int i = 0; i < steps; ++i) {
      adam.set_lr(lr * (final_lr_share + (1 - final_lr_share) * 0.5 * (1 + std::cos(M_PI * i / steps))));
      tape().clear();
      trainer.model().params().zero_grad();
      models::VaeTrainer::Loss l = trainer.loss(on_tape(), &noise);
      tape().backward(l.total);
      adam.step();
      (i == 0 ? first : last) = l.reconstruction.val()(0, 0);
    }
    const double last_at_mean = reconstruction_at_mean();
    tape().clear();
    INFO(models::to_string(variant) << ": reconstruction at the posterior mean " << first_at_mean << " -> " << last_at_mean
                                    << ", sampled " << first << " -> " << last);
    REQUIRE(std::isfinite(last));
    REQUIRE(std::isfinite(last_at_mean));
    CHECK(last_at_mean < 1e-3 * first_at_mean);
    CHECK(last < 1e-3 * first);
  }
}

TEST_CASE("a resumed variational run gives the same losses as an uninterrupted one", "[variational]") {
  for (auto variant : {models::Variant::Actor, models::Variant::HitDvae}) {
    ModelConfig c = tiny_vae(variant);
    std::vector<double> straight, resumed;
    {
      models::VaeTrainer t(c, suhmo::testing::tiny_training_config(), suhmo::testing::tiny_tracks());
      for (int i = 0; i < 6; ++i) straight.push_back(t.step().g_loss);
    }
    std::string bytes;
    {
      models::VaeTrainer t(c, suhmo::testing::tiny_training_config(), suhmo::testing::tiny_tracks());
      for (int i = 0; i < 3; ++i) resumed.push_back(t.step().g_loss);
      bytes = nn::serialize_checkpoint(t.checkpoint());
    }
    models::VaeTrainer t(c, suhmo::testing::tiny_training_config(), suhmo::testing::tiny_tracks());
    t.restore(nn::parse_checkpoint(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), "memory"));
    REQUIRE(t.iteration() == 3);
    for (int i = 0; i < 3; ++i) resumed.push_back(t.step().g_loss);
    INFO(models::to_string(variant));
    for (std::size_t i = 0; i < straight.size(); ++i) CHECK(resumed[i] == straight[i]);
    // Training moves the weights: the losses are not all the same.
    CHECK(straight.front() != straight.back());
  }
}

TEST_CASE("the variational models generate beyond their training window", "[variational]") {
  for (auto variant : {models::Variant::Actor, models::Variant::HitDvae}) {
    ModelConfig c = tiny_vae(variant);
    auto trainer = models::make_trainer(c, suhmo::testing::tiny_training_config(), suhmo::testing::tiny_tracks());
    for (int i = 0; i < 3; ++i) REQUIRE(trainer->step().finite());
    Eigen::RowVectorXd reference = suhmo::testing::tiny_tracks()[0].frames.row(0);
    models::AnimatorOptions o;
    o.samples = 3;
    std::vector<TrackMatrix> seqs = models::animate(trainer->averaged_generator(), reference, 50, o);  // > pred_len 4
    REQUIRE(seqs.size() == 3);
    for (const TrackMatrix& s : seqs) {
      REQUIRE(s.rows() == 51);
      REQUIRE(s.allFinite());
      REQUIRE((s.row(0) - reference).cwiseAbs().maxCoeff() == 0.0);
    }
    // Latent noise makes the samples differ, and the same seed repeats them.
    CHECK((seqs[0] - seqs[1]).cwiseAbs().maxCoeff() > 0);
    std::vector<TrackMatrix> again = models::animate(trainer->averaged_generator(), reference, 50, o);
    CHECK((again[2] - seqs[2]).cwiseAbs().maxCoeff() == 0.0);
  }
}

TEST_CASE("ACTOR without chaining refuses a sequence longer than its window", "[variational]") {
  ModelConfig c = tiny_vae(models::Variant::Actor);
  c.chain_windows = false;
  nn::Rng rng(1);
  auto g = models::make_generator(c, rng);
  Eigen::RowVectorXd reference = suhmo::testing::tiny_tracks()[0].frames.row(0);
  models::AnimatorOptions o;
  CHECK(models::animate(*g, reference, c.pred_len, o)[0].rows() == c.pred_len + 1);
  REQUIRE_THROWS_WITH(models::animate(*g, reference, c.pred_len + 1, o), Catch::Contains("chain_windows") && Catch::Contains("pred_len"));
}

TEST_CASE("variational settings are validated", "[variational]") {
  ModelConfig c = tiny_vae(models::Variant::Actor);
  c.kl_weight = -1;
  REQUIRE_THROWS_WITH(c.validate(), Catch::Contains("kl_weight"));
  c = tiny_vae(models::Variant::HitDvae);
  c.velocity_modes = 4;
  REQUIRE_THROWS_WITH(c.validate(), Catch::Contains("velocity_modes"));
  models::TrainConfig t = suhmo::testing::tiny_training_config();
  t.burn_in = 10;
  REQUIRE_THROWS_WITH(models::validate_for_vae(t), Catch::Contains("burn_in"));
  // The variant names round-trip through the config text.
  for (auto variant : {models::Variant::Actor, models::Variant::HitDvae}) {
    ModelConfig m = tiny_vae(variant);
    CHECK(ModelConfig::parse(m.to_text()).variant == variant);
  }
}
