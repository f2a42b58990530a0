#include "nn/module.hpp"

#include <cmath>

SUHMO_BEGIN
namespace nn {

void fill_uniform(MatMap m, Real bound, Rng& rng) {
  std::uniform_real_distribution<double> u(-static_cast<double>(bound), static_cast<double>(bound));
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<Real>(u(rng));
}

void fill_normal(MatMap m, Real stddev, Rng& rng) {
  std::normal_distribution<double> n(0.0, static_cast<double>(stddev));
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<Real>(n(rng));
}

}  // namespace nn
SUHMO_END
