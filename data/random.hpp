// Portable random draws for the data pipeline (window sampling, augmentation, synthetic data).
//
// The <random> distributions (uniform_int_distribution, normal_distribution, ...) are not
// specified bit-for-bit, so the same seed gives different data under libstdc++ and libc++.
// std::mt19937_64 itself is fully specified; everything here is built from its raw output so a
// seed means the same thing on every platform.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace suhmo::data {

using Rng = std::mt19937_64;

/// Uniform double in [0, 1), from the top 53 bits of one draw.
inline double uniform01(Rng& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

inline double uniform(Rng& rng, double lo, double hi) { return lo + (hi - lo) * uniform01(rng); }

/// Uniform integer in [0, n), n > 0. Rejection sampling, because `rng() % n` is biased.
inline std::uint64_t uniform_index(Rng& rng, std::uint64_t n) {
  const std::uint64_t limit = UINT64_MAX - UINT64_MAX % n;  // largest multiple of n, exclusive
  std::uint64_t r;
  do r = rng();
  while (r >= limit);
  return r % n;
}

inline bool bernoulli(Rng& rng, double p) { return uniform01(rng) < p; }

/// Standard normal by Box-Muller. One draw per call (the second variate is discarded) so the
/// generator state never depends on hidden caching.
inline double normal(Rng& rng) {
  const double u1 = 1.0 - uniform01(rng);  // (0, 1]: log stays finite
  const double u2 = uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

inline double normal(Rng& rng, double mean, double stddev) { return mean + stddev * normal(rng); }

}  // namespace suhmo::data
