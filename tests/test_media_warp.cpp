// Tests of media/warp: Bowyer-Watson Delaunay and the piecewise-affine warp.
#include <catch2/catch.hpp>

#include <cmath>
#include <set>

#include "media/warp.hpp"

using namespace suhmo;
using namespace suhmo::media;

namespace {
// A face-like ring of 68 landmarks (two interleaved rings, so the interior is triangulated too).
std::vector<double> ring_face(double cx, double cy) {
  std::vector<double> f(kFrameDim);
  for (int i = 0; i < kNumLandmarks; ++i) {
    const double a = 2 * M_PI * i / kNumLandmarks, r = i % 2 ? 20.0 : 35.0;
    f[2 * i] = cx + r * std::cos(a);
    f[2 * i + 1] = cy + r * std::sin(a);
  }
  return f;
}

Image texture(int w, int h) {
  Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img.at(x, y) = {0.5f + 0.5f * static_cast<float>(std::sin(0.3 * x)), 0.5f + 0.5f * static_cast<float>(std::cos(0.2 * y)),
                      static_cast<float>((x * 7 + y * 3) % 11) / 10.f};
  return img;
}

double triangle_area(const std::vector<Point2>& p, const Triangle& t) {
  return 0.5 * ((p[t.b].x - p[t.a].x) * (p[t.c].y - p[t.a].y) - (p[t.b].y - p[t.a].y) * (p[t.c].x - p[t.a].x));
}
}  // namespace

TEST_CASE("Delaunay of a square with a centre point gives four triangles", "[media]") {
  const std::vector<Point2> pts = {{0, 0}, {10, 0}, {10, 10}, {0, 10}, {5, 5}};
  const std::vector<Triangle> tris = delaunay_triangulation(pts);
  REQUIRE(tris.size() == 4);
  double area = 0;
  for (const Triangle& t : tris) {
    CHECK(triangle_area(pts, t) > 0);  // consistently oriented
    area += triangle_area(pts, t);
    CHECK((t.a == 4 || t.b == 4 || t.c == 4));
  }
  CHECK(area == Approx(100.0));
}

TEST_CASE("Delaunay triangles have empty circumcircles and tile the hull", "[media]") {
  std::vector<Point2> pts = frame_points(ring_face(60, 50));
  const auto border = border_points(120, 100, pts, pts);
  pts.insert(pts.end(), border.begin(), border.end());
  const std::vector<Triangle> tris = delaunay_triangulation(pts);
  // Euler: a triangulation of n points with h on the hull has 2n - h - 2 triangles; hull = 8.
  CHECK(tris.size() == 2 * pts.size() - 8 - 2);
  double area = 0;
  for (const Triangle& t : tris) {
    area += triangle_area(pts, t);
    // Circumcircle emptiness (strict, with tolerance).
    const Point2 a = pts[t.a], b = pts[t.b], c = pts[t.c];
    const double d = 2 * (a.x * (b.y - c.y) + b.x * (c.y - a.y) + c.x * (a.y - b.y));
    const double ux = ((a.x * a.x + a.y * a.y) * (b.y - c.y) + (b.x * b.x + b.y * b.y) * (c.y - a.y) + (c.x * c.x + c.y * c.y) * (a.y - b.y)) / d;
    const double uy = ((a.x * a.x + a.y * a.y) * (c.x - b.x) + (b.x * b.x + b.y * b.y) * (a.x - c.x) + (c.x * c.x + c.y * c.y) * (b.x - a.x)) / d;
    const double r2 = (a.x - ux) * (a.x - ux) + (a.y - uy) * (a.y - uy);
    for (size_t i = 0; i < pts.size(); ++i) {
      if (static_cast<int>(i) == t.a || static_cast<int>(i) == t.b || static_cast<int>(i) == t.c) continue;
      const double d2 = (pts[i].x - ux) * (pts[i].x - ux) + (pts[i].y - uy) * (pts[i].y - uy);
      CHECK(d2 >= r2 * (1 - 1e-9));
    }
  }
  const double w = border[4].x - border[0].x, h = border[4].y - border[0].y;
  CHECK(area == Approx(w * h));
}

TEST_CASE("warping with identical landmarks returns the image", "[media]") {
  const Image img = texture(96, 80);
  const std::vector<double> face = ring_face(48, 40);
  const Image out = warp_face(img, face, face);
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      CHECK(out.at(x, y).r == Approx(img.at(x, y).r).margin(1e-5));
      CHECK(out.at(x, y).b == Approx(img.at(x, y).b).margin(1e-5));
    }
}

TEST_CASE("translating the landmarks translates the face interior", "[media]") {
  const Image img = texture(120, 100);
  const std::vector<double> src = ring_face(60, 50);
  std::vector<double> dst = src;
  const int dx = 5, dy = -3;
  for (int i = 0; i < kNumLandmarks; ++i) dst[2 * i] += dx, dst[2 * i + 1] += dy;
  const Image out = warp_face(img, src, dst);
  // Inside the inner ring (radius 20 around the moved centre) the warp is a pure translation.
  int checked = 0;
  for (int y = 0; y < out.height(); ++y)
    for (int x = 0; x < out.width(); ++x) {
      if (std::hypot(x - (60 + dx), y - (50 + dy)) > 17) continue;
      const Rgb o = out.at(x, y), s = img.at(x - dx, y - dy);
      CHECK(o.r == Approx(s.r).margin(1e-4));
      CHECK(o.g == Approx(s.g).margin(1e-4));
      ++checked;
    }
  CHECK(checked > 500);
  // Towards the image corners the displacement fades out (the border points are fixed).
  std::vector<Point2> s = frame_points(src), d = frame_points(dst);
  const auto border = border_points(120, 100, s, d);
  s.insert(s.end(), border.begin(), border.end());
  d.insert(d.end(), border.begin(), border.end());
  const PiecewiseAffineWarp warp(s, d, 120, 100);
  const Point2 centre = warp.source_of(60 + dx, 50 + dy);
  CHECK(centre.x == Approx(60));
  CHECK(centre.y == Approx(50));
  for (auto [x, y] : {std::pair{0, 0}, std::pair{119, 0}, std::pair{0, 99}, std::pair{119, 99}}) {
    const Point2 p = warp.source_of(x, y);
    CHECK(std::hypot(p.x - x, p.y - y) < 0.5 * std::hypot(dx, dy));
  }
}
