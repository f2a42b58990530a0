// Piecewise-affine image warping driven by facial landmarks (the basis for animating a photo
// with generated motion).
//
// The 68 destination landmarks plus 8 fixed border points (corners and edge midpoints of a
// rectangle enclosing the image and every landmark, identical in source and destination, so
// the image outside the face stays put) are Delaunay-triangulated (Bowyer-Watson). Every
// output pixel finds its destination triangle, maps through that triangle's affine transform
// to the source image, and is sampled bilinearly there. Source and destination triangles
// share vertex indices, so the mesh is the same on both sides; if landmarks cross over
// (a fold), the warp stays defined but is no longer one-to-one there.
#pragma once

#include <array>
#include <span>
#include <vector>

#include "raster/image.hpp"
#include "raster/raster.hpp"

namespace suhmo::media {

struct Triangle {
  int a = 0, b = 0, c = 0;  // indices into the point list; cross(b - a, c - a) > 0
};

/// Delaunay triangulation (Bowyer-Watson, O(n^2), fine for ~100 points). Exact duplicates are
/// triangulated once (the later copy is left out); degenerate (zero-area) triangles are dropped.
std::vector<Triangle> delaunay_triangulation(std::span<const Point2> points);

/// The 68 landmarks of an interleaved frame (136 values) as points.
std::vector<Point2> frame_points(std::span<const double> frame136);

/// 8 border points (corners + edge midpoints) of the rectangle enclosing [0, width-1] x
/// [0, height-1] and all given points, expanded by `margin` pixels.
std::array<Point2, 8> border_points(int width, int height, std::span<const Point2> a, std::span<const Point2> b,
                                    double margin = 2.0);

class PiecewiseAffineWarp {
 public:
  /// `src`, `dst`: corresponding control points (same count, >= 3) in pixel coordinates; the
  /// output image is width x height. The triangulation is built on `dst`.
  PiecewiseAffineWarp(std::span<const Point2> src, std::span<const Point2> dst, int width, int height);

  /// Warps `source` (any size; sampled with clamp-to-edge) into the destination geometry.
  Image apply(const Image& source) const;

  const std::vector<Triangle>& triangles() const { return triangles_; }
  /// Source position of output pixel (x, y); pixels outside every triangle map to themselves.
  Point2 source_of(int x, int y) const;

 private:
  struct Affine {
    double a, b, c, d, e, f;  // src = (a x + b y + c, d x + e y + f)
  };
  std::vector<Triangle> triangles_;
  std::vector<Affine> affines_;
  std::vector<int> owner_;  // per output pixel: triangle index, -1 = none
  int width_, height_;
};

/// Convenience: warps `source` (its own pixel grid) so the face at `src136` moves to `dst136`,
/// with the 8 border points added automatically. Output has the source's size.
Image warp_face(const Image& source, std::span<const double> src136, std::span<const double> dst136);

}  // namespace suhmo::media
