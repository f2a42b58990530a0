// Principal component analysis, used to bring landmark features (136 to ~10k dimensions) down to a
// few components before the Fréchet distance.
//
// Why: the test split yields only ~100-300 windows, and a covariance estimated from N samples in d
// dimensions is rank-deficient when d >= N and noisy unless N >> d. The basis is fitted once on
// real *train* features and then shared by every set that is compared, so all sets live in the
// same coordinates.
#pragma once

#include <Eigen/Core>

namespace suhmo::metrics {

class Pca {
 public:
  /// How many components to keep: `components` if > 0, else the fewest whose eigenvalues reach
  /// `variance_fraction` of the total variance.
  struct Options {
    int components = 0;
    double variance_fraction = 0.95;
  };

  Pca() = default;

  /// Fits on `features` (N x d, one sample a row). Eigendecomposes the d x d covariance, or the
  /// N x N Gram matrix when N < d (same nonzero spectrum); when both exceed 512 and a fixed k is
  /// asked for, finds the k leading components by block subspace iteration instead (seconds saved
  /// per fit on ~1000 motion windows of ~2-10k dimensions).
  static Pca fit(const Eigen::MatrixXd& features, const Options& options);

  /// Scores of each row: (x - mean) · components, N x k.
  Eigen::MatrixXd project(const Eigen::MatrixXd& features) const;

  int components() const { return static_cast<int>(basis_.cols()); }
  int input_dim() const { return static_cast<int>(mean_.size()); }
  const Eigen::VectorXd& eigenvalues() const { return eigenvalues_; }  // kept ones, descending
  double total_variance() const { return total_variance_; }            // over all d directions
  double explained_fraction() const;

 private:
  Eigen::VectorXd mean_;         // d
  Eigen::MatrixXd basis_;        // d x k, orthonormal columns
  Eigen::VectorXd eigenvalues_;  // k
  double total_variance_ = 0;
};

}  // namespace suhmo::metrics
