#include "losses/velocity_moments.hpp"

SUHMO_BEGIN
namespace losses {

Var stacked_displacements(const std::vector<Var>& positions, int lag) {
  ad::check_shape(lag >= 1 && positions.size() > static_cast<std::size_t>(lag), "stacked_displacements",
                  "needs lag >= 1 and more than lag frames");
  const auto l = static_cast<std::size_t>(lag);
  std::vector<Var> v;
  v.reserve(positions.size() - l);
  for (std::size_t t = l; t < positions.size(); ++t) v.push_back(ad::sub(positions[t], positions[t - l]));
  return ad::concat_rows(v);
}

Var stacked_velocities(const std::vector<Var>& positions) { return stacked_displacements(positions, 1); }

Var velocity_moment_matching(Var velocities, const Mat& directions, const Mat& real_moments, const ad::ProcessMean& across) {
  ad::check_shape(velocities.cols() == directions.rows() && real_moments.rows() == 1 && real_moments.cols() == directions.cols(),
                  "velocity_moment_matching", "needs velocities (N, D), directions (D, K) and moments (1, K)");
  ad::check_shape(real_moments.minCoeff() > 0, "velocity_moment_matching", "needs positive real moments");
  MatMap offset = ad::tape().new_value(1, real_moments.cols());
  MatMap target = ad::tape().new_value(1, real_moments.cols());
  offset = real_moments * Real(0.01);
  target = (real_moments + offset).array().log().matrix();
  MatMap inverse = ad::tape().new_value(1, real_moments.cols());
  inverse = real_moments.cwiseInverse();
  Var c = ad::matmul(velocities, ad::tape().constant(directions));
  Var moments = ad::batch_mean_over_rows(ad::square(c), across);
  Var ratio = ad::sub(ad::log(ad::add(moments, ad::tape().constant(offset))), ad::tape().constant(target));
  Var bias = ad::mul_rowvec(ad::square(ad::batch_mean_over_rows(c, across)), ad::tape().constant(inverse));
  return ad::mean_all(ad::add(ad::square(ratio), bias));
}

Var displacement_mean_matching(Var displacements, const Mat& directions, const Mat& real_moments, const ad::ProcessMean& across) {
  ad::check_shape(displacements.cols() == directions.rows() && real_moments.rows() == 1 && real_moments.cols() == directions.cols(),
                  "displacement_mean_matching", "needs displacements (N, D), directions (D, K) and moments (1, K)");
  ad::check_shape(real_moments.minCoeff() > 0, "displacement_mean_matching", "needs positive real moments");
  MatMap inverse = ad::tape().new_value(1, real_moments.cols());
  inverse = real_moments.cwiseInverse();
  Var mean = ad::batch_mean_over_rows(ad::matmul(displacements, ad::tape().constant(directions)), across);
  return ad::mean_all(ad::mul_rowvec(ad::square(mean), ad::tape().constant(inverse)));
}

Var continuation_spread_shortfall(Var differences, const Mat& directions, const Mat& real_moments, const ad::ProcessMean& across) {
  ad::check_shape(differences.cols() == directions.rows() && real_moments.rows() == 1 && real_moments.cols() == directions.cols(),
                  "continuation_spread_shortfall", "needs differences (N, D), directions (D, K) and moments (1, K)");
  ad::check_shape(real_moments.minCoeff() > 0, "continuation_spread_shortfall", "needs positive real moments");
  MatMap offset = ad::tape().new_value(1, real_moments.cols());
  MatMap target = ad::tape().new_value(1, real_moments.cols());
  offset = real_moments * Real(0.01);
  target = (real_moments + offset).array().log().matrix();
  Var c = ad::matmul(differences, ad::tape().constant(directions));
  Var spread = ad::log(ad::add(ad::batch_mean_over_rows(ad::square(c), across), ad::tape().constant(offset)));
  return ad::mean_all(ad::relu(ad::sub(ad::tape().constant(target), spread)));
}

}  // namespace losses
SUHMO_END
