// Fréchet distance via two symmetric eigendecompositions (see frechet.hpp for the formula).
#include "metrics/frechet.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace suhmo::metrics {
namespace {

// Eigenvalues more negative than this fraction of the largest one cannot be rounding error:
// the matrix is genuinely indefinite and needs the ridge.
constexpr double kNegativeTolerance = 1e-8;
constexpr double kRidgeScale = 1e-6;

struct SymmetricEigen {
  Eigen::VectorXd values;
  Eigen::MatrixXd vectors;
  bool indefinite = false;
};

// Eigendecomposition of the symmetric part of m (the input may carry rounding asymmetry).
// Eigenvalues within the solver's absolute accuracy (~ d eps x largest) of 0 are set to 0: for
// rank-deficient covariances they are rounding noise, and their square roots (~1e-8 x largest)
// would otherwise leak into the trace term.
SymmetricEigen symmetric_eigen(const Eigen::MatrixXd& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(0.5 * (m + m.transpose()));
  SymmetricEigen e{solver.eigenvalues(), solver.eigenvectors(), false};
  const double largest = e.values.cwiseAbs().maxCoeff();
  e.indefinite = e.values.minCoeff() < -kNegativeTolerance * largest;
  const double noise = static_cast<double>(m.rows()) * std::numeric_limits<double>::epsilon() * largest;
  e.values = (e.values.array() > noise).select(e.values, 0.0);
  return e;
}

struct TraceTerm {
  double value;
  bool indefinite;
};

// Tr(Sa + Sb - 2 (Sa^½ Sb Sa^½)^½), flagging whether any matrix involved was indefinite.
TraceTerm trace_term(const Eigen::MatrixXd& sa, const Eigen::MatrixXd& sb) {
  const SymmetricEigen ea = symmetric_eigen(sa);
  const Eigen::MatrixXd sqrt_sa = ea.vectors * ea.values.cwiseSqrt().asDiagonal() * ea.vectors.transpose();
  const SymmetricEigen eb = symmetric_eigen(sb);  // only to detect an indefinite Sb
  const SymmetricEigen em = symmetric_eigen(sqrt_sa * sb * sqrt_sa);
  const double value = sa.trace() + sb.trace() - 2.0 * em.values.cwiseSqrt().sum();
  return {value, ea.indefinite || eb.indefinite || em.indefinite || !std::isfinite(value)};
}

void check_inputs(const GaussianStats& a, const GaussianStats& b) {
  const Eigen::Index d = a.mean.size();
  if (b.mean.size() != d || a.cov.rows() != d || a.cov.cols() != d || b.cov.rows() != d || b.cov.cols() != d)
    throw std::invalid_argument("frechet_distance: dimension mismatch");
  if (!a.mean.allFinite() || !b.mean.allFinite() || !a.cov.allFinite() || !b.cov.allFinite())
    throw std::invalid_argument("frechet_distance: non-finite statistics");
}

}  // namespace

GaussianStats fit_gaussian(const Eigen::MatrixXd& features) {
  if (features.rows() < 2) throw std::invalid_argument("fit_gaussian: need at least 2 samples");
  GaussianStats s;
  s.count = features.rows();
  s.mean = features.colwise().mean().transpose();
  const Eigen::MatrixXd centred = features.rowwise() - s.mean.transpose();
  s.cov = centred.transpose() * centred / static_cast<double>(s.count - 1);
  return s;
}

FrechetResult frechet_distance(const GaussianStats& a, const GaussianStats& b) {
  check_inputs(a, b);
  FrechetResult r;
  r.mean_term = (a.mean - b.mean).squaredNorm();
  TraceTerm t = trace_term(a.cov, b.cov);
  if (t.indefinite) {
    const Eigen::Index d = a.mean.size();
    r.ridge_used = kRidgeScale * 0.5 * (a.cov.trace() + b.cov.trace()) / static_cast<double>(d);
    const Eigen::MatrixXd ridge = r.ridge_used * Eigen::MatrixXd::Identity(d, d);
    t = trace_term(a.cov + ridge, b.cov + ridge);
  }
  r.trace_term = t.value;
  r.distance = std::max(0.0, r.mean_term + r.trace_term);
  return r;
}

}  // namespace suhmo::metrics
