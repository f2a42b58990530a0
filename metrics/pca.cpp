// PCA by symmetric eigendecomposition of the covariance or of the Gram matrix (see pca.hpp).
#include "metrics/pca.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <random>
#include <stdexcept>

namespace suhmo::metrics {
namespace {

struct Spectrum {
  Eigen::VectorXd values;   // descending
  Eigen::MatrixXd vectors;  // d x m, orthonormal columns in feature space
};

// All eigenpairs of the covariance C = X^T X / (N - 1) of the centred data X, sorted descending.
Spectrum full_spectrum(const Eigen::MatrixXd& centred) {
  const double n1 = static_cast<double>(centred.rows() - 1);
  Spectrum s;
  if (centred.rows() >= centred.cols()) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(centred.transpose() * centred / n1);
    s.values = solver.eigenvalues().reverse();
    s.vectors = solver.eigenvectors().rowwise().reverse();
    return s;
  }
  // Gram route: if X X^T u = l u then X^T u / ||X^T u|| is an eigenvector of X^T X with the
  // same eigenvalue l, and ||X^T u|| = sqrt(l).
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(centred * centred.transpose() / n1);
  s.values = solver.eigenvalues().reverse();
  const Eigen::MatrixXd u = solver.eigenvectors().rowwise().reverse();
  s.vectors = centred.transpose() * u;
  for (Eigen::Index j = 0; j < s.vectors.cols(); ++j) {
    const double norm = s.vectors.col(j).norm();
    if (norm > 0) s.vectors.col(j) /= norm;
  }
  return s;
}

Eigen::MatrixXd orthonormal_basis(const Eigen::MatrixXd& m) {
  return Eigen::HouseholderQR<Eigen::MatrixXd>(m).householderQ() * Eigen::MatrixXd::Identity(m.rows(), m.cols());
}

// Rayleigh-Ritz: the eigenpairs of C restricted to the span of the orthonormal columns of q.
Spectrum ritz_pairs(const Eigen::MatrixXd& centred, const Eigen::MatrixXd& q) {
  const Eigen::MatrixXd z = centred * q;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(z.transpose() * z / static_cast<double>(centred.rows() - 1));
  return {solver.eigenvalues().reverse(), q * solver.eigenvectors().rowwise().reverse()};
}

// The leading eigenpairs of C by block subspace iteration on a block twice as wide as needed,
// from a fixed-seed start so the basis is reproducible. Each iteration costs three products of X
// with a thin block; about 10 iterations settle the wanted Ritz values to 1e-12 x the largest on
// our motion windows (eigenvectors then agree to ~1e-6).
Spectrum leading_spectrum(const Eigen::MatrixXd& centred, int wanted) {
  constexpr int kMaxIterations = 300;
  constexpr double kTolerance = 1e-12;
  const Eigen::Index width = std::min<Eigen::Index>(2 * wanted + 8, std::min(centred.rows(), centred.cols()));
  std::mt19937_64 rng(0x5eed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd q = Eigen::MatrixXd::NullaryExpr(centred.cols(), width, [&] { return normal(rng); });
  q = orthonormal_basis(q);
  Spectrum s = ritz_pairs(centred, q);
  for (int it = 0; it < kMaxIterations; ++it) {
    q = orthonormal_basis(centred.transpose() * (centred * s.vectors));
    Spectrum next = ritz_pairs(centred, q);
    const double change = (next.values.head(wanted) - s.values.head(wanted)).cwiseAbs().maxCoeff();
    s = std::move(next);
    if (change <= kTolerance * s.values(0)) break;
  }
  return s;
}

constexpr Eigen::Index kMaxDenseSize = 512;

int components_to_keep(const Eigen::VectorXd& values, double total, const Pca::Options& options) {
  // Directions with no variance (rank deficiency, or the Gram route's null space) are never kept.
  const double floor = 1e-12 * std::max(values(0), 0.0);
  const int usable = static_cast<int>((values.array() > floor).count());
  if (options.components > 0) return std::min(options.components, usable);
  double cumulative = 0;
  for (int k = 0; k < usable; ++k) {
    cumulative += values(k);
    if (cumulative >= options.variance_fraction * total) return k + 1;
  }
  return usable;
}

}  // namespace

Pca Pca::fit(const Eigen::MatrixXd& features, const Options& options) {
  if (features.rows() < 2) throw std::invalid_argument("Pca::fit: need at least 2 samples");
  Pca p;
  p.mean_ = features.colwise().mean().transpose();
  const Eigen::MatrixXd centred = features.rowwise() - p.mean_.transpose();
  p.total_variance_ = centred.squaredNorm() / static_cast<double>(features.rows() - 1);
  // A dense eigendecomposition costs seconds beyond ~500 dimensions (N x N or d x d), the
  // iteration ~30 products of X with a thin block. Only a fixed k allows the iteration (a
  // variance fraction needs the whole spectrum).
  const Eigen::Index dense_size = std::min(centred.rows(), centred.cols());
  const bool iterative = options.components > 0 && dense_size > kMaxDenseSize && 4 * options.components < dense_size;
  const Spectrum s = iterative ? leading_spectrum(centred, options.components) : full_spectrum(centred);
  const int k = components_to_keep(s.values, p.total_variance_, options);
  if (k == 0) throw std::invalid_argument("Pca::fit: features have no variance");
  p.basis_ = s.vectors.leftCols(k);
  p.eigenvalues_ = s.values.head(k);
  return p;
}

Eigen::MatrixXd Pca::project(const Eigen::MatrixXd& features) const {
  if (features.cols() != mean_.size()) throw std::invalid_argument("Pca::project: dimension mismatch");
  return (features.rowwise() - mean_.transpose()) * basis_;
}

double Pca::explained_fraction() const {
  return total_variance_ > 0 ? eigenvalues_.sum() / total_variance_ : 0.0;
}

}  // namespace suhmo::metrics
