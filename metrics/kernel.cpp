// Kernel distance (see kernel.hpp).
#include "metrics/kernel.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>
#include <vector>

namespace suhmo::metrics {
namespace {

void check(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  if (a.rows() < 2 || b.rows() < 2) throw std::invalid_argument("kernel distance: each set needs at least 2 samples");
  if (a.cols() != b.cols() || a.cols() == 0) throw std::invalid_argument("kernel distance: feature dimensions differ");
  if (!a.allFinite() || !b.allFinite()) throw std::invalid_argument("kernel distance: non-finite features");
}

double mmd2_full(const Eigen::MatrixXd& kaa, const Eigen::MatrixXd& kbb, const Eigen::MatrixXd& kab) {
  const double m = static_cast<double>(kaa.rows()), n = static_cast<double>(kbb.rows());
  return (kaa.sum() - kaa.trace()) / (m * (m - 1)) + (kbb.sum() - kbb.trace()) / (n * (n - 1)) - 2 * kab.sum() / (m * n);
}

// MMD²_u from precomputed kernel matrices restricted to index sets ia (into a) and ib (into b).
double mmd2_from(const Eigen::MatrixXd& kaa, const Eigen::MatrixXd& kbb, const Eigen::MatrixXd& kab,
                 const std::vector<Eigen::Index>& ia, const std::vector<Eigen::Index>& ib) {
  const Eigen::MatrixXd saa = kaa(ia, ia), sbb = kbb(ib, ib), sab = kab(ia, ib);
  return mmd2_full(saa, sbb, sab);
}

std::vector<Eigen::Index> draw(Eigen::Index total, Eigen::Index count, std::mt19937_64& rng) {
  std::vector<Eigen::Index> idx(static_cast<std::size_t>(total));
  std::iota(idx.begin(), idx.end(), Eigen::Index{0});
  for (Eigen::Index i = 0; i < count; ++i) {  // partial Fisher-Yates
    std::uniform_int_distribution<Eigen::Index> pick(i, total - 1);
    std::swap(idx[static_cast<std::size_t>(i)], idx[static_cast<std::size_t>(pick(rng))]);
  }
  idx.resize(static_cast<std::size_t>(count));
  return idx;
}

}  // namespace

Eigen::MatrixXd polynomial_kernel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const double d = static_cast<double>(a.cols());
  return ((a * b.transpose()).array() / d + 1.0).cube().matrix();
}

double mmd2_unbiased(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  check(a, b);
  return mmd2_full(polynomial_kernel(a, a), polynomial_kernel(b, b), polynomial_kernel(a, b));
}

KernelDistance kernel_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const KernelOptions& o) {
  check(a, b);
  const Eigen::MatrixXd kaa = polynomial_kernel(a, a), kbb = polynomial_kernel(b, b), kab = polynomial_kernel(a, b);
  KernelDistance r;
  r.m = static_cast<long>(a.rows()), r.n = static_cast<long>(b.rows());
  r.value = o.scale * mmd2_full(kaa, kbb, kab);
  const Eigen::Index smaller = std::min(a.rows(), b.rows());
  const Eigen::Index s = std::min<Eigen::Index>(o.max_subset, smaller / 2);
  r.subset_size = static_cast<long>(s);
  if (s < 2 || o.subsets < 2) return r;
  std::mt19937_64 rng(o.seed);
  double sum = 0, sum2 = 0;
  for (int k = 0; k < o.subsets; ++k) {
    const double v = mmd2_from(kaa, kbb, kab, draw(a.rows(), s, rng), draw(b.rows(), s, rng));
    sum += v, sum2 += v * v;
  }
  const double mean = sum / o.subsets;
  const double var = std::max(0.0, (sum2 - o.subsets * mean * mean) / (o.subsets - 1));
  r.se = o.scale * std::sqrt(var) * std::sqrt(static_cast<double>(s) / static_cast<double>(smaller));
  return r;
}

}  // namespace suhmo::metrics
