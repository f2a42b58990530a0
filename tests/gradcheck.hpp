// One generic finite-difference gradient check, used by every op, layer and model test.
//
// In float64, following PyTorch's gradcheck defaults (eps 1e-6, atol 1e-5, rtol 1e-3):
//  1. y = f(x); a random Gaussian upstream gradient R defines the scalar L = sum(R * y) (dlib).
//  2. Analytical gradients of L by one backward pass; all must be finite.
//  3. Reentrancy: a second forward/backward on a fresh tape must give bitwise-equal gradients.
//  4. Linearity: a zero upstream gradient gives exactly zero input gradients.
//  5. Accumulation: input gradients pre-filled with 1 end as 1 + g (backward adds, never assigns).
//  6. Central differences of L per input coordinate (sampled beyond max_coords), under NoGrad.
//  7. |a - n| <= atol + rtol |n| per coordinate; a failure names the op, the input, the worst
//     element (flat index and row,col) with both values, and the first pairs.
#pragma once

#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "autograd/ops.hpp"

namespace suhmo::test {

using ad::Var;

struct GradcheckOptions {
  double eps = 1e-6, atol = 1e-5, rtol = 1e-3;
  int max_coords = 512;  ///< per input; beyond it a random subset of coordinates is checked
  std::uint64_t seed = 42;
};

struct GradcheckReport {
  bool ok = true;
  std::string message;
};

using GradFn = std::function<Var(const std::vector<Var>&)>;

/// Checks d sum(R * f(x)) / dx for every input in `inputs` (all are differentiated).
/// `name` is used in messages (the op or layer under test).
GradcheckReport gradcheck(const std::string& name, const GradFn& f, const std::vector<Mat>& inputs,
                          const GradcheckOptions& options = {});

/// Gaussian matrix (seeded).
Mat randn(Index rows, Index cols, std::mt19937_64& rng, double stddev = 1.0);
/// Uniform matrix in [lo, hi].
Mat uniform(Index rows, Index cols, std::mt19937_64& rng, double lo, double hi);

}  // namespace suhmo::test

#define REQUIRE_GRADCHECK(...)                                   \
  do {                                                           \
    auto suhmo_report_ = ::suhmo::test::gradcheck(__VA_ARGS__);  \
    INFO(suhmo_report_.message);                                 \
    REQUIRE(suhmo_report_.ok);                                   \
  } while (0)
