// Kernel distance: the KID construction (Bińkowski et al., "Demystifying MMD GANs", ICLR 2018)
// on our embedded features, the unbiased companion of the Fréchet distances (frechet.hpp).
//
// MMD²_u = 1/(m(m-1)) Σ_{i≠j} k(a_i, a_j) + 1/(n(n-1)) Σ_{i≠j} k(b_i, b_j) − 2/(mn) Σ_{i,j} k(a_i, b_j)
// with the cubic polynomial kernel k(x, y) = (xᵀy / d + 1)³, d the feature dimension. Unbiased at
// any sample size (a Fréchet distance in k dimensions carries a positive bias of about k²/N), so
// it can be slightly negative for two samples of one distribution.
//
// Value: MMD²_u over all samples. KID averages the estimate over random subsets; the average of
// a U-statistic over *all* subsets of a given size is the U-statistic of the whole sample, so the
// full-sample value is that average without the subset noise.
// Standard error: the standard deviation of MMD²_u over `subsets` random subsets of s samples of
// each set (without replacement; s = min(max_subset, ⌊min(m, n) / 2⌋), so the subsets differ),
// scaled by sqrt(s / min(m, n)) because the estimate's variance falls like 1/N when the two
// distributions differ. Near zero (same distribution) it falls faster, so the error is then
// conservative.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace suhmo::metrics {

struct KernelOptions {
  int subsets = 100;
  int max_subset = 1000;
  double scale = 100;        ///< reported value and error are MMD²_u times this (readable numbers)
  std::uint64_t seed = 1;    ///< of the subset draws (affects the error only)
};

struct KernelDistance {
  double value = 0;          ///< scale x MMD²_u over all samples
  double se = 0;             ///< scale x standard error (see the file comment); 0 when sets are too small
  long m = 0, n = 0;         ///< samples in each set
  long subset_size = 0;
};

/// The cubic polynomial kernel matrix between the rows of a (m x d) and b (n x d).
Eigen::MatrixXd polynomial_kernel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

/// Unbiased MMD² with the cubic polynomial kernel (unscaled). Requires m, n >= 2 and equal d.
double mmd2_unbiased(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

/// Scaled MMD²_u with its standard error. Throws std::invalid_argument if m or n < 2, the
/// dimensions differ, or the features are not finite.
KernelDistance kernel_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const KernelOptions& options = {});

}  // namespace suhmo::metrics
