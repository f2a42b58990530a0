// Tests of the finite-difference R1 penalty (losses/gradient_penalty.hpp): the estimate meets the
// gradient norm it stands for, its gradient checks, and the trainer adds it to every D's loss.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "autograd/ops.hpp"
#include "losses/gradient_penalty.hpp"
#include "models/trainer.hpp"
#include "tests/gradcheck.hpp"
#include "tests/tiny_model.hpp"

using namespace suhmo;
using namespace suhmo::ad;

TEST_CASE("R1 estimate: gamma/2 times the squared input gradient of linear and curved discriminators", "[losses][r1]") {
  std::mt19937_64 rng(4);
  const Index n = 4000, d = 12;
  const Mat x = test::randn(n, d, rng);
  const Mat w_frame = test::randn(d, 1, rng), w_marginal = test::randn(d, 1, rng);
  const double gamma = 3.0, step = 1e-3;
  data::Rng noise(11);
  Var input = tape().constant(x);
  Var moved = losses::perturbed_inputs({input}, step, noise)[0];
  // Frame stream linear (gradient w), marginal stream tanh(x w) (gradient sech^2(x w) w), joint
  // stream constant in x (no gradient, no penalty).
  auto scores = [&](Var v) {
    return losses::Scores{matmul(v, tape().constant(w_frame)), ad::tanh(matmul(v, tape().constant(w_marginal))),
                          tape().constant(Mat::Ones(n, 1))};
  };
  const double estimate = losses::finite_difference_r1(scores(input), scores(moved), step, gamma).val()(0, 0);
  const Eigen::ArrayXd sech2 = 1.0 - (x * w_marginal).array().tanh().square();
  const double exact = gamma / 2 * (w_frame.squaredNorm() + (sech2.square() * w_marginal.squaredNorm()).mean());
  INFO("estimate " << estimate << ", exact " << exact);
  // One random direction per row: the mean over 4000 rows is within a few percent.
  CHECK(std::abs(estimate - exact) < 0.06 * exact);
  // The direction is a constant: moving the real input moves both scores alike.
  CHECK((moved.val() - input.val()).cwiseAbs().maxCoeff() < 10 * step);
  CHECK((moved.val() - input.val()).cwiseAbs().maxCoeff() > 0.5 * step);
  tape().clear();
}

TEST_CASE("R1 estimate: the gradient checks with respect to both scores of every stream", "[gradcheck][losses][r1]") {
  std::mt19937_64 rng(6);
  REQUIRE_GRADCHECK(
      "finite_difference_r1",
      [&](const std::vector<Var>& in) {
        return losses::finite_difference_r1({in[0], in[1], in[2]}, {in[3], in[4], in[5]}, 0.1, 2.0);
      },
      {test::randn(8, 1, rng), test::randn(4, 1, rng), test::randn(2, 1, rng), test::randn(8, 1, rng), test::randn(4, 1, rng),
       test::randn(2, 1, rng)});
}

TEST_CASE("the trainer adds the R1 penalty to the discriminators' loss only when asked", "[models][r1]") {
  for (auto variant : {models::Variant::Rnn, models::Variant::Transformer}) {
    for (double gamma : {0.0, 10.0}) {
      models::TrainConfig t = suhmo::testing::tiny_training_config();
      t.r1_gamma = gamma;
      models::Trainer trainer(suhmo::testing::tiny_model_config(variant), t, suhmo::testing::tiny_tracks());
      for (int i = 0; i < 5; ++i) {
        const models::StepStats s = trainer.step();
        REQUIRE(s.finite());
        // d_loss is the three hinge terms plus the penalty, which is positive for a D that depends on its input.
        const double hinges = s.d_frame + s.d_marginal + s.d_joint;
        INFO("variant " << static_cast<int>(variant) << ", gamma " << gamma << ": d_loss " << s.d_loss << ", hinges " << hinges);
        if (gamma == 0.0) CHECK(s.d_loss == Approx(hinges).epsilon(1e-5));
        else CHECK(s.d_loss > hinges + 1e-6);
      }
    }
  }
}

TEST_CASE("with spectral norm the R1 estimate does not depend on its step: both forwards see the same sigma", "[models][r1]") {
  // Every training forward moves the power-iteration vectors; if the perturbed forward started
  // from moved vectors, the score difference would carry a sigma change that the 1 / step^2
  // weight blows up, ten times more for a step ten times smaller.
  auto penalty = [](double step) {
    models::ModelConfig c = suhmo::testing::tiny_model_config(models::Variant::Rnn);
    c.spectral_norm_d = true;
    models::TrainConfig t = suhmo::testing::tiny_training_config();
    t.r1_gamma = 1.0;
    t.r1_step = step;
    models::Trainer trainer(c, t, suhmo::testing::tiny_tracks());
    const models::StepStats s = trainer.step();
    return s.d_loss - (s.d_frame + s.d_marginal + s.d_joint);
  };
  const double coarse = penalty(1e-3), fine = penalty(1e-4);
  INFO("penalty with step 1e-3: " << coarse << ", with 1e-4: " << fine);
  REQUIRE(coarse > 0);
  CHECK(fine == Approx(coarse).epsilon(0.2));
}
