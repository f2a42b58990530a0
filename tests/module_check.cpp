#include "tests/module_check.hpp"

#include <cmath>

namespace suhmo::test {

using namespace suhmo::ad;

void check_module(const std::string& name, ParamStore& store, const std::vector<Mat>& data, const GradFn& module,
                  std::size_t max_params) {
  if (!data.empty()) REQUIRE_GRADCHECK(name + " (inputs)", module, data);
  std::mt19937_64 rng(99);
  tape().clear();
  std::vector<Var> xs;
  for (const Mat& m : data) xs.push_back(tape().constant(m));
  store.zero_grad();
  Var y = module(xs);
  Mat R = randn(y.rows(), y.cols(), rng);
  y.grad() += R;
  tape().backward_from_seeded(y);
  std::vector<Real> analytic(store.grads(), store.grads() + store.size());
  tape().clear();
  auto loss = [&]() {
    NoGrad ng;
    TapeScope scope;
    std::vector<Var> c;
    for (const Mat& m : data) c.push_back(tape().constant(m));
    return (module(c).val().array() * R.array()).sum();
  };
  const double eps = 1e-6;
  std::uniform_int_distribution<std::size_t> pick(0, store.size() - 1);
  const bool all = store.size() <= max_params;
  const std::size_t checks = all ? store.size() : max_params;
  for (std::size_t k = 0; k < checks; ++k) {
    std::size_t i = all ? k : pick(rng);
    std::string param;
    for (const ParamInfo& p : store.params())
      if (i >= p.offset && i < p.offset + static_cast<std::size_t>(p.rows * p.cols)) param = p.name;
    if (param.ends_with("weight_u")) continue;  // spectral-norm state, not a parameter
    // Data the model stores (velocity modes, shape model): constants by design, with no gradient.
    if (param == "velocity_basis" || param == "mean_shape" || param == "expression_basis" || param == "pose_spread") continue;
    Real saved = store.values()[i];
    store.values()[i] = saved + eps;
    double plus = loss();
    store.values()[i] = saved - eps;
    double minus = loss();
    store.values()[i] = saved;
    double numeric = (plus - minus) / (2 * eps);
    INFO(name << ": parameter " << param << " flat index " << i << " analytical " << analytic[i] << " numerical " << numeric);
    REQUIRE(std::abs(analytic[i] - numeric) <= 1e-5 + 1e-3 * std::abs(numeric));
  }
}

}  // namespace suhmo::test
