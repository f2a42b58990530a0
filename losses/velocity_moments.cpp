#include "losses/velocity_moments.hpp"

#include <string>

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

namespace {

/// The shared contract of the moment terms: rows x (N, D) projected on `directions` (D, K),
/// compared with positive data moments (1, K). `rows` names x in the message.
void check_moment_inputs(const char* op, const char* rows, Var x, const Mat& directions, const Mat& real_moments) {
  ad::check_shape(x.cols() == directions.rows() && real_moments.rows() == 1 && real_moments.cols() == directions.cols(), op,
                  std::string("needs ") + rows + " (N, D), directions (D, K) and moments (1, K)");
  ad::check_shape(real_moments.minCoeff() > 0, op, "needs positive real moments");
}

/// log(m + e) against log(r + e), e = 0.01 r: the scale-free comparison of a second moment m with
/// the data's r that stays finite (and keeps its gradient) where m is 0.
struct LogMoments {
  Var floor;   ///< e (1, K)
  Var target;  ///< log(r + e) (1, K)
  Var log_of(Var moments) const { return ad::log(ad::add(moments, floor)); }
};
LogMoments log_moments(const Mat& real_moments) {
  MatMap floor = ad::tape().new_value(1, real_moments.cols());
  MatMap target = ad::tape().new_value(1, real_moments.cols());
  floor = real_moments * Real(0.01);
  target = (real_moments + floor).array().log().matrix();
  return {ad::tape().constant(floor), ad::tape().constant(target)};
}

/// 1 / r (1, K), a constant: the unit of a squared mean.
Var inverse_moments(const Mat& real_moments) {
  MatMap inverse = ad::tape().new_value(1, real_moments.cols());
  inverse = real_moments.cwiseInverse();
  return ad::tape().constant(inverse);
}

}  // namespace

Var velocity_moment_matching(Var velocities, const Mat& directions, const Mat& real_moments, const ad::ProcessMean& across) {
  check_moment_inputs("velocity_moment_matching", "velocities", velocities, directions, real_moments);
  const LogMoments log_real = log_moments(real_moments);
  Var c = ad::matmul(velocities, ad::tape().constant(directions));
  Var ratio = ad::sub(log_real.log_of(ad::batch_mean_over_rows(ad::square(c), across)), log_real.target);
  Var bias = ad::mul_rowvec(ad::square(ad::batch_mean_over_rows(c, across)), inverse_moments(real_moments));
  return ad::mean_all(ad::add(ad::square(ratio), bias));
}

Var displacement_mean_matching(Var displacements, const Mat& directions, const Mat& real_moments, const ad::ProcessMean& across) {
  check_moment_inputs("displacement_mean_matching", "displacements", displacements, directions, real_moments);
  Var mean = ad::batch_mean_over_rows(ad::matmul(displacements, ad::tape().constant(directions)), across);
  return ad::mean_all(ad::mul_rowvec(ad::square(mean), inverse_moments(real_moments)));
}

Var continuation_spread_shortfall(Var differences, const Mat& directions, const Mat& real_moments, const ad::ProcessMean& across) {
  check_moment_inputs("continuation_spread_shortfall", "differences", differences, directions, real_moments);
  const LogMoments log_real = log_moments(real_moments);
  Var c = ad::matmul(differences, ad::tape().constant(directions));
  return ad::mean_all(ad::relu(ad::sub(log_real.target, log_real.log_of(ad::batch_mean_over_rows(ad::square(c), across)))));
}

}  // namespace losses
SUHMO_END
