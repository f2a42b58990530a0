// Gaussian fits and the Fréchet (2-Wasserstein) distance between them: the core of FLD, FMD and
// t-FMD, our landmark-space analogues of FID / FVD / t-FID (paper §4.2).
//
// d²(a, b) = ||mu_a - mu_b||² + Tr(Sa + Sb - 2 (Sa^½ Sb Sa^½)^½).
// The authors' code (spec §7) uses scipy's sqrtm(Sa Sb), a non-symmetric product whose square root
// can come out complex; we use the equivalent symmetric form, where both square roots are of
// positive semi-definite matrices and two symmetric eigendecompositions suffice.
#pragma once

#include <Eigen/Core>

namespace suhmo::metrics {

/// Mean and covariance (n - 1 normalisation) of N samples of a d-dimensional feature.
struct GaussianStats {
  Eigen::VectorXd mean;  // d
  Eigen::MatrixXd cov;   // d x d
  Eigen::Index count = 0;
};

/// Fits a Gaussian to `features` (N x d, one sample a row). Requires N >= 2.
GaussianStats fit_gaussian(const Eigen::MatrixXd& features);

struct FrechetResult {
  double distance = 0;    // mean_term + trace_term, clamped at 0
  double mean_term = 0;   // ||mu_a - mu_b||²
  double trace_term = 0;  // Tr(Sa + Sb - 2 (Sa^½ Sb Sa^½)^½)
  double ridge_used = 0;  // eps added to both diagonals (0 when the covariances were usable as is)
};

/// Fréchet distance between two Gaussians of the same dimension. Eigenvalues that are negative only
/// by rounding are clamped to 0. If a covariance is clearly indefinite (eigenvalue below
/// -1e-8 x its largest), a ridge eps = 1e-6 x mean diagonal is added to both and reported.
/// Throws std::invalid_argument on mismatched dimensions or non-finite statistics.
FrechetResult frechet_distance(const GaussianStats& a, const GaussianStats& b);

}  // namespace suhmo::metrics
