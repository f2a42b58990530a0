#include "models/variational.hpp"

#include <random>

#include "autograd/ops.hpp"

SUHMO_BEGIN
namespace models {

Var standard_normal_noise(Index rows, Index cols, nn::Rng& rng) {
  MatMap eps = ad::tape().new_value(rows, cols);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (Index i = 0; i < eps.size(); ++i) eps.data()[i] = static_cast<Real>(normal(rng));
  return ad::tape().constant(eps);
}

Var posterior_noise(Index rows, Index cols, nn::Rng* rng) {
  if (rng != nullptr) return standard_normal_noise(rows, cols, *rng);
  MatMap zeros = ad::tape().new_value(rows, cols);
  zeros.setZero();
  return ad::tape().constant(zeros);
}

namespace {
Var reorder(Var x, Index batch, Index steps, bool to_batch_major) {
  SUHMO_CHECK_SHAPE(x.rows() == batch * steps, "time_to_batch_major", ad::shape_str(x) + " is not " + std::to_string(batch) +
                                                                            " sequences of " + std::to_string(steps) + " steps");
  Index* index = ad::tape().scratch_array<Index>(static_cast<std::size_t>(x.rows()));
  for (Index b = 0; b < batch; ++b)
    for (Index t = 0; t < steps; ++t) {
      if (to_batch_major)
        index[b * steps + t] = t * batch + b;
      else
        index[t * batch + b] = b * steps + t;
    }
  return ad::gather_rows(x, index, x.rows());
}
}  // namespace

Var time_to_batch_major(Var x, Index batch, Index steps) { return reorder(x, batch, steps, true); }
Var batch_to_time_major(Var x, Index batch, Index steps) { return reorder(x, batch, steps, false); }

}  // namespace models
SUHMO_END
