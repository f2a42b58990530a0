// The kernel distance (metrics/kernel.hpp): it matches the brute-force definition, is unbiased
// (mean over many draws of one distribution ~ 0, where the Fréchet distance is clearly positive),
// and grows with a real difference.
#include <catch2/catch.hpp>

#include <random>

#include "metrics/frechet.hpp"
#include "metrics/kernel.hpp"

using namespace suhmo::metrics;

namespace {

Eigen::MatrixXd gaussian(int n, int d, double shift, std::mt19937_64& rng) {
  std::normal_distribution<double> z(0.0, 1.0);
  Eigen::MatrixXd x(n, d);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) x(i, j) = z(rng) + (j == 0 ? shift : 0.0);
  return x;
}

double brute(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const double d = static_cast<double>(a.cols());
  auto k = [&](const Eigen::RowVectorXd& x, const Eigen::RowVectorXd& y) { return std::pow(x.dot(y) / d + 1, 3); };
  const double m = static_cast<double>(a.rows()), n = static_cast<double>(b.rows());
  double saa = 0, sbb = 0, sab = 0;
  for (int i = 0; i < a.rows(); ++i)
    for (int j = 0; j < a.rows(); ++j)
      if (i != j) saa += k(a.row(i), a.row(j));
  for (int i = 0; i < b.rows(); ++i)
    for (int j = 0; j < b.rows(); ++j)
      if (i != j) sbb += k(b.row(i), b.row(j));
  for (int i = 0; i < a.rows(); ++i)
    for (int j = 0; j < b.rows(); ++j) sab += k(a.row(i), b.row(j));
  return saa / (m * (m - 1)) + sbb / (n * (n - 1)) - 2 * sab / (m * n);
}

}  // namespace

TEST_CASE("kernel distance: matches the definition", "[metrics][kmd]") {
  std::mt19937_64 rng(1);
  const Eigen::MatrixXd a = gaussian(7, 3, 0, rng), b = gaussian(5, 3, 0.5, rng);
  CHECK(mmd2_unbiased(a, b) == Approx(brute(a, b)).epsilon(1e-12));
  KernelOptions o;
  o.scale = 10;
  CHECK(kernel_distance(a, b, o).value == Approx(10 * brute(a, b)).epsilon(1e-12));
  CHECK_THROWS_AS(mmd2_unbiased(a.topRows(1), b), std::invalid_argument);
  CHECK_THROWS_AS(mmd2_unbiased(a, b.leftCols(2)), std::invalid_argument);
}

TEST_CASE("kernel distance: unbiased where the Frechet distance is not", "[metrics][kmd]") {
  std::mt19937_64 rng(2);
  double kmd = 0, fd = 0;
  const int draws = 40;
  for (int k = 0; k < draws; ++k) {
    const Eigen::MatrixXd a = gaussian(60, 16, 0, rng), b = gaussian(60, 16, 0, rng);
    kmd += mmd2_unbiased(a, b) / draws;
    fd += frechet_distance(fit_gaussian(a), fit_gaussian(b)).distance / draws;
  }
  // Per-draw MMD² of two samples of 60 is of order 1e-2; the mean of 40 draws is near 0, while
  // the Fréchet distance sits at its bias of roughly k²/N ~ 4 (two sets of N = 60).
  CHECK(std::abs(kmd) < 0.01);
  CHECK(fd > 2.0);
}

TEST_CASE("kernel distance: grows with the difference and reports an error", "[metrics][kmd]") {
  std::mt19937_64 rng(3);
  const Eigen::MatrixXd a = gaussian(300, 16, 0, rng);
  const KernelDistance same = kernel_distance(a, gaussian(300, 16, 0, rng));
  const KernelDistance near = kernel_distance(a, gaussian(300, 16, 1.0, rng));
  const KernelDistance far = kernel_distance(a, gaussian(300, 16, 3.0, rng));
  CHECK(same.subset_size == 150);
  CHECK(same.m == 300);
  CHECK(std::abs(same.value) < 3 * same.se + 1e-3);
  CHECK(near.value > 3 * near.se);
  CHECK(far.value > 4 * near.value);
  CHECK(far.se > 0);
}
