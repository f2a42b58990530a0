// A stand-in for 68 face landmarks in the media tests: points on an ellipse-ish ring (distinct,
// non-collinear, alternating radii) around (cx, cy), interleaved x, y.
#pragma once

#include <cmath>
#include <vector>

#include "data/landmarks.hpp"

namespace suhmo::testing {

inline std::vector<double> ring_face(double cx, double cy, double r) {
  std::vector<double> f;
  for (int i = 0; i < kNumLandmarks; ++i) {
    const double a = 2 * M_PI * i / kNumLandmarks, rr = r * (i % 2 ? 1.0 : 0.6);
    f.push_back(cx + rr * std::cos(a));
    f.push_back(cy + 1.2 * rr * std::sin(a));
  }
  return f;
}

}  // namespace suhmo::testing
