// Adam, StepLR and gradient clipping (nn/optim.hpp) against hand-computed values.
// The 5-step PyTorch trajectory of Adam on an LSTM model is in test_torch_parity.cpp.
#include <omp.h>

#include <cmath>
#include <limits>
#include <random>

#include <catch2/catch.hpp>

#include "nn/optim.hpp"

using namespace suhmo;
using namespace suhmo::nn;

namespace {

/// f(p) = p0^2 + 3 p1^2 with the gradient (2 p0, 6 p1) written into the store by hand.
void quadratic_grad(ad::ParamStore& s) {
  s.grads()[0] = 2 * s.values()[0];
  s.grads()[1] = 6 * s.values()[1];
}

}  // namespace

TEST_CASE("Adam follows the hand-computed trajectory on a quadratic", "[optim][adam]") {
  ad::ParamStore s;
  s.add("p", 1, 2).value() << 1.0, -2.0;  // one parameter: values()[0] and [1] are adjacent
  Adam adam(s, {.lr = 0.1, .beta1 = 0.5, .beta2 = 0.999, .eps = 1e-8});
  // Step 1: m_hat = g and v_hat = g^2, so each p moves by lr * g / (|g| + eps):
  //   p0 = 1 - 0.1 * 2 / (2 + 1e-8) = 0.9000000005,  p1 = -2 + 0.1 * 12 / (12 + 1e-8).
  // Step 2 (p0): g = 1.800000001, m = 0.5*1 + 0.5*g = 1.4000000005, m_hat = m / 0.75,
  //   v = 0.999*0.004 + 0.001*g^2 = 0.007236..., v_hat = v / (1 - 0.999^2) = v / 0.001999,
  //   p0 -= 0.1 * m_hat / (sqrt(v_hat) + 1e-8) = 0.80188760...
  // Step 3 likewise. Values computed in float64 (and identical to torch.optim.Adam's).
  const double expected[3][2] = {{0.9000000005, -1.9000000000833333},
                                 {0.8018876030811648, -1.800886006601974},
                                 {0.7069713135659215, -1.7032161031907862}};
  for (int t = 0; t < 3; ++t) {
    quadratic_grad(s);
    adam.step();
    REQUIRE(adam.step_count() == t + 1);
    CHECK(s.values()[0] == Approx(expected[t][0]).epsilon(1e-14));
    CHECK(s.values()[1] == Approx(expected[t][1]).epsilon(1e-14));
  }
}

TEST_CASE("Adam state: zero gradients keep parameters, reset and set_step_count", "[optim][adam]") {
  ad::ParamStore s;
  s.add("w", 2, 3).value().setConstant(0.5);
  Adam adam(s);  // PyTorch defaults
  REQUIRE(adam.options().beta1 == 0.9);
  REQUIRE(adam.options().beta2 == 0.999);
  REQUIRE(adam.options().eps == 1e-8);
  adam.step();  // g = 0, m = v = 0: the update is 0 / (0 + eps) = 0
  for (std::size_t i = 0; i < s.size(); ++i) REQUIRE(s.values()[i] == 0.5);

  s.grads()[0] = 1.0;
  adam.step();
  REQUIRE(s.adam_m()[0] != 0.0);
  REQUIRE(s.adam_v()[0] != 0.0);
  adam.reset();
  REQUIRE(adam.step_count() == 0);
  for (std::size_t i = 0; i < s.size(); ++i) REQUIRE((s.adam_m()[i] == 0.0 && s.adam_v()[i] == 0.0));
  adam.set_step_count(7);
  REQUIRE(adam.step_count() == 7);
  REQUIRE_THROWS_AS(adam.set_step_count(-1), std::invalid_argument);
  adam.set_lr(0.25);
  REQUIRE(adam.lr() == 0.25);
}

TEST_CASE("Adam refuses a store that grew after it was created", "[optim][adam]") {
  ad::ParamStore s;
  s.add("w", 1, 2);
  Adam adam(s);
  s.add("late", 1, 1);
  REQUIRE_THROWS_WITH(adam.step(), Catch::Contains("grew from 2 to"));
}

TEST_CASE("Adam rejects invalid hyper-parameters", "[optim][adam]") {
  ad::ParamStore s;
  s.add("w", 1, 1);
  REQUIRE_THROWS_AS(Adam(s, {.lr = -1}), std::invalid_argument);
  REQUIRE_THROWS_AS(Adam(s, {.beta1 = 1.0}), std::invalid_argument);
  REQUIRE_THROWS_AS(Adam(s, {.eps = 0}), std::invalid_argument);
}

TEST_CASE("StepLR decays by gamma every step_size iterations", "[optim][lr]") {
  StepLR sched(1e-3, 10, 0.5);
  CHECK(sched.lr_at(0) == 1e-3);
  CHECK(sched.lr_at(9) == 1e-3);
  CHECK(sched.lr_at(10) == 5e-4);
  CHECK(sched.lr_at(19) == 5e-4);
  CHECK(sched.lr_at(25) == 2.5e-4);
  ad::ParamStore s;
  s.add("w", 1, 1);
  Adam adam(s, {.lr = 1});
  sched.apply(adam, 30);
  CHECK(adam.lr() == 1.25e-4);
  REQUIRE_THROWS_AS(StepLR(1e-3, 0, 0.5), std::invalid_argument);
  REQUIRE_THROWS_AS(sched.lr_at(-1), std::invalid_argument);
}

TEST_CASE("clip_grad_norm scales to max_norm across all parameters and returns the old norm", "[optim][clip]") {
  ad::ParamStore s;
  s.add("a", 1, 1);
  s.add("b", 1, 2);
  auto set = [&](double a, double b0, double b1) {
    s.param(0).grad()(0, 0) = a;
    s.param(1).grad()(0, 0) = b0;
    s.param(1).grad()(0, 1) = b1;
  };

  set(3, 0, 4);  // global norm 5, split over two parameters
  REQUIRE(global_grad_norm(s) == 5.0);
  REQUIRE(clip_grad_norm(s, 1.0) == 5.0);
  const double coef = 1.0 / (5.0 + 1e-6);  // PyTorch: max_norm / (norm + 1e-6)
  CHECK(s.param(0).grad()(0, 0) == Approx(3 * coef).epsilon(1e-15));
  CHECK(s.param(1).grad()(0, 1) == Approx(4 * coef).epsilon(1e-15));
  CHECK(global_grad_norm(s) < 1.0);

  set(3, 0, 4);  // below the limit: untouched
  REQUIRE(clip_grad_norm(s, 10.0) == 5.0);
  CHECK(s.param(0).grad()(0, 0) == 3.0);
  CHECK(s.param(1).grad()(0, 1) == 4.0);

  set(0, 0, 0);  // zero gradient stays zero (no 0/0)
  REQUIRE(clip_grad_norm(s, 1.0) == 0.0);
  CHECK(s.grads()[0] == 0.0);

  set(std::numeric_limits<double>::quiet_NaN(), 1, 1);  // non-finite: reported, left alone
  REQUIRE(std::isnan(clip_grad_norm(s, 1.0)));
  CHECK(s.param(1).grad()(0, 0) == 1.0);
  REQUIRE_THROWS_AS(clip_grad_norm(s, 0.0), std::invalid_argument);
}

TEST_CASE("global_grad_norm is bitwise the same with 1 and 2 threads", "[optim][clip]") {
  ad::ParamStore s;
  s.add("big", 301, 97);  // several reduction chunks
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  for (std::size_t i = 0; i < s.size(); ++i) s.grads()[i] = n01(rng);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const double one = global_grad_norm(s);
  omp_set_num_threads(2);
  const double two = global_grad_norm(s);
  omp_set_num_threads(threads);
  REQUIRE(one == two);
  double ref = 0;
  for (std::size_t i = 0; i < s.size(); ++i) ref += s.grads()[i] * s.grads()[i];
  CHECK(one == Approx(std::sqrt(ref)).epsilon(1e-12));
}
