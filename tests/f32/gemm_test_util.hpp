// What the float32 GEMM back-end tests share: random operands, the error against a float64
// product, and the kept-weight check every back end with kept copies must pass.
#pragma once

#include <functional>
#include <random>
#include <span>

#include <catch2/catch.hpp>

#include "autograd/gemm.hpp"

namespace suhmo::test {

using Mat64 = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

inline Mat random_mat(Index rows, Index cols, std::mt19937_64& rng) {
  std::normal_distribution<float> n(0.0f, 1.0f);
  Mat m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = n(rng);
  return m;
}

/// Relative error of a float32 result against the float64 product of the same inputs.
inline double rel_error(const Mat& got, const Mat64& want) {
  return (got.cast<double>() - want).norm() / std::max(1e-300, want.norm());
}

/// Float32 GEMM agrees with float64 to about sqrt(k) * 2^-24 relative; this bound is loose enough for
/// k up to a few thousand and still catches any wrong element, stride or transposition.
inline constexpr double kTolerance = 2e-5;

/// Three training-step-like scopes over weight W (rows x cols), each with four uses of x W^T (as in
/// nn::Linear and the LSTM) and dY W (their backward), W changing between scopes as the optimiser
/// changes it: every product must be that of the current W, and from the second use on
/// `kept_bytes()` must have grown by at least `min_growth` bytes (the copies exist).
inline void check_kept_weights_over_scopes(Mat& W, std::mt19937_64& rng, const std::function<std::size_t()>& kept_bytes,
                                           std::size_t min_growth) {
  const std::span<const Real> weights(W.data(), static_cast<std::size_t>(W.size()));
  const std::size_t before = kept_bytes();
  for (int step = 0; step < 3; ++step) {
    {
      ad::ConstantOperandScope scope({weights});
      for (int use = 0; use < 4; ++use) {
        Mat x = random_mat(120, W.cols(), rng), dy = random_mat(120, W.rows(), rng);
        Mat y(120, W.rows()), dx(120, W.cols());
        ad::gemm(ad::operand(x), ad::operand(W, true), y, false);
        ad::gemm(ad::operand(dy), ad::operand(W), dx, false);
        INFO("step " << step << " use " << use);
        CHECK(rel_error(y, Mat64(x.cast<double>() * W.cast<double>().transpose())) < kTolerance);
        CHECK(rel_error(dx, Mat64(dy.cast<double>() * W.cast<double>())) < kTolerance);
      }
      CHECK(kept_bytes() >= before + min_growth);
    }
    W.array() += 1.0f;  // the optimiser's update, between scopes: the kept copies are stale now
  }
}

}  // namespace suhmo::test
