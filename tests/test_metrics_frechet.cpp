// Fréchet distance and Gaussian fits against closed forms.
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <random>

#include "metrics/frechet.hpp"

using namespace suhmo::metrics;
using Catch::Detail::Approx;

namespace {

GaussianStats gaussian(const Eigen::VectorXd& mean, const Eigen::MatrixXd& cov) { return {mean, cov, 100}; }

Eigen::MatrixXd random_spd(int d, std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Eigen::MatrixXd a(d, d);
  for (int i = 0; i < a.size(); ++i) a.data()[i] = n(rng);
  return a * a.transpose() + 0.1 * Eigen::MatrixXd::Identity(d, d);
}

Eigen::MatrixXd random_rotation(int d, std::mt19937_64& rng) {
  Eigen::MatrixXd a = random_spd(d, rng);
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(a).eigenvectors();
}

}  // namespace

TEST_CASE("fit_gaussian uses the n-1 covariance", "[metrics]") {
  Eigen::MatrixXd x(4, 2);
  x << 1, 0, 3, 0, 5, 2, 7, 2;
  const GaussianStats s = fit_gaussian(x);
  REQUIRE(s.count == 4);
  REQUIRE(s.mean(0) == Approx(4));
  REQUIRE(s.mean(1) == Approx(1));
  REQUIRE(s.cov(0, 0) == Approx(20.0 / 3));  // (9 + 1 + 1 + 9) / 3
  REQUIRE(s.cov(1, 1) == Approx(4.0 / 3));
  REQUIRE(s.cov(0, 1) == Approx(8.0 / 3));   // (3 + 1 + 1 + 3) / 3
  REQUIRE_THROWS(fit_gaussian(Eigen::MatrixXd::Ones(1, 2)));
}

TEST_CASE("Frechet distance of identical Gaussians is 0", "[metrics]") {
  std::mt19937_64 rng(3);
  const Eigen::MatrixXd c = random_spd(6, rng);
  const Eigen::VectorXd m = Eigen::VectorXd::LinSpaced(6, -1, 1);
  const FrechetResult r = frechet_distance(gaussian(m, c), gaussian(m, c));
  REQUIRE(r.distance == Approx(0).margin(1e-9));
  REQUIRE(r.ridge_used == 0);
}

TEST_CASE("Frechet distance in 1-D is dmu^2 + (s1 - s2)^2", "[metrics]") {
  const FrechetResult r = frechet_distance(gaussian(Eigen::VectorXd::Constant(1, 1.5), Eigen::MatrixXd::Constant(1, 1, 4.0)),
                                           gaussian(Eigen::VectorXd::Constant(1, -0.5), Eigen::MatrixXd::Constant(1, 1, 9.0)));
  REQUIRE(r.mean_term == Approx(4.0));
  REQUIRE(r.trace_term == Approx(1.0));  // (2 - 3)^2
  REQUIRE(r.distance == Approx(5.0));
}

TEST_CASE("Frechet distance of diagonal and commuting covariances", "[metrics]") {
  const Eigen::Vector3d la(1.0, 4.0, 0.25), lb(9.0, 1.0, 0.25);
  const double expected = (la.cwiseSqrt() - lb.cwiseSqrt()).squaredNorm();  // 4 + 1 + 0
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  SECTION("diagonal") {
    const FrechetResult r = frechet_distance(gaussian(zero, la.asDiagonal()), gaussian(zero, lb.asDiagonal()));
    REQUIRE(r.distance == Approx(expected));
  }
  SECTION("commuting (shared eigenvectors)") {
    std::mt19937_64 rng(5);
    const Eigen::MatrixXd q = random_rotation(3, rng);
    const Eigen::MatrixXd sa = q * la.asDiagonal() * q.transpose();
    const Eigen::MatrixXd sb = q * lb.asDiagonal() * q.transpose();
    REQUIRE(frechet_distance(gaussian(zero, sa), gaussian(zero, sb)).distance == Approx(expected));
  }
}

TEST_CASE("Frechet distance of non-commuting 2x2 covariances", "[metrics]") {
  // For a 2x2 PSD M, Tr sqrt(M) = sqrt(Tr M + 2 sqrt(det M)); with M = Sa^1/2 Sb Sa^1/2,
  // Tr M = Tr(Sa Sb) and det M = det Sa det Sb.
  Eigen::Matrix2d sa, sb;
  sa << 2, 0.5, 0.5, 1;
  sb << 1, -0.3, -0.3, 3;
  const double tr_sqrt = std::sqrt((sa * sb).trace() + 2 * std::sqrt(sa.determinant() * sb.determinant()));
  const FrechetResult r = frechet_distance(gaussian(Eigen::Vector2d(1, 0), sa), gaussian(Eigen::Vector2d(0, 2), sb));
  REQUIRE(r.mean_term == Approx(5.0));
  REQUIRE(r.trace_term == Approx(sa.trace() + sb.trace() - 2 * tr_sqrt));
  REQUIRE(frechet_distance(gaussian(Eigen::Vector2d(0, 2), sb), gaussian(Eigen::Vector2d(1, 0), sa)).distance ==
          Approx(r.distance));
}

TEST_CASE("Frechet distance of rank-deficient covariances", "[metrics]") {
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  SECTION("orthogonal supports: nothing in common") {
    const Eigen::Matrix3d sa = Eigen::Vector3d(2, 0, 0).asDiagonal();
    const Eigen::Matrix3d sb = Eigen::Vector3d(0, 3, 0).asDiagonal();
    const FrechetResult r = frechet_distance(gaussian(zero, sa), gaussian(zero, sb));
    REQUIRE(r.distance == Approx(5.0));
    REQUIRE(r.ridge_used == 0);
  }
  SECTION("sample covariance from fewer samples than dimensions") {
    std::mt19937_64 rng(11);
    std::normal_distribution<double> n;
    Eigen::MatrixXd x(5, 12);
    for (int i = 0; i < x.size(); ++i) x.data()[i] = n(rng);
    const GaussianStats a = fit_gaussian(x);
    const FrechetResult same = frechet_distance(a, a);
    REQUIRE(same.distance == Approx(0).margin(1e-8));
    REQUIRE(same.ridge_used == 0);
    // Scaling all samples about the mean by c scales the covariance by c^2: trace term (c - 1)^2 Tr Sa.
    GaussianStats b = a;
    b.cov *= 4.0;
    REQUIRE(frechet_distance(a, b).distance == Approx(a.cov.trace()).epsilon(1e-8));
  }
}

TEST_CASE("Frechet distance is invariant to a common rotation", "[metrics]") {
  std::mt19937_64 rng(7);
  const int d = 8;
  const GaussianStats a = gaussian(Eigen::VectorXd::LinSpaced(d, 0, 1), random_spd(d, rng));
  const GaussianStats b = gaussian(Eigen::VectorXd::LinSpaced(d, 1, -1), random_spd(d, rng));
  const Eigen::MatrixXd q = random_rotation(d, rng);
  const GaussianStats ra = gaussian(q * a.mean, q * a.cov * q.transpose());
  const GaussianStats rb = gaussian(q * b.mean, q * b.cov * q.transpose());
  REQUIRE(frechet_distance(ra, rb).distance == Approx(frechet_distance(a, b).distance).epsilon(1e-9));
}

TEST_CASE("Frechet distance adds and reports a ridge only for indefinite covariances", "[metrics]") {
  const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
  Eigen::Matrix2d indefinite;
  indefinite << 1, 0, 0, -0.5;
  const FrechetResult r = frechet_distance(gaussian(zero, indefinite), gaussian(zero, Eigen::Matrix2d::Identity()));
  REQUIRE(r.ridge_used > 0);
  REQUIRE(std::isfinite(r.distance));
  REQUIRE_THROWS(frechet_distance(gaussian(zero, Eigen::Matrix2d::Identity()),
                                  gaussian(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity())));
}
