// Bowyer-Watson Delaunay triangulation and the piecewise-affine warp (see warp.hpp).
#include "media/warp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <utility>

namespace suhmo::media {

// ---------------------------------------------------------------------------------------------
// Delaunay (Bowyer-Watson)
// ---------------------------------------------------------------------------------------------
namespace {
double cross(Point2 o, Point2 a, Point2 b) { return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x); }

struct WorkTriangle {
  int v[3];
  Point2 centre;
  double radius2;
};

WorkTriangle make_triangle(const std::vector<Point2>& p, int i, int j, int k) {
  // Orient consistently (positive cross product) so later area tests have one sign.
  if (cross(p[i], p[j], p[k]) < 0) std::swap(j, k);
  const Point2 a = p[i], b = p[j], c = p[k];
  const double d = 2 * (a.x * (b.y - c.y) + b.x * (c.y - a.y) + c.x * (a.y - b.y));
  WorkTriangle t{{i, j, k}, {0, 0}, std::numeric_limits<double>::infinity()};
  if (std::abs(d) > 1e-12) {
    const double a2 = a.x * a.x + a.y * a.y, b2 = b.x * b.x + b.y * b.y, c2 = c.x * c.x + c.y * c.y;
    t.centre = {(a2 * (b.y - c.y) + b2 * (c.y - a.y) + c2 * (a.y - b.y)) / d,
                (a2 * (c.x - b.x) + b2 * (a.x - c.x) + c2 * (b.x - a.x)) / d};
    t.radius2 = (a.x - t.centre.x) * (a.x - t.centre.x) + (a.y - t.centre.y) * (a.y - t.centre.y);
  }
  return t;
}

bool in_circumcircle(const WorkTriangle& t, Point2 p) {
  const double dx = p.x - t.centre.x, dy = p.y - t.centre.y;
  // Relative tolerance: points on the circle (cocircular grids) count as inside, which keeps
  // the cavity star-shaped instead of leaving slivers.
  return dx * dx + dy * dy <= t.radius2 * (1 + 1e-12);
}

// The cavity's boundary: edges that belong to exactly one bad triangle.
std::vector<std::pair<int, int>> cavity_boundary(const std::vector<WorkTriangle>& bad) {
  std::map<std::pair<int, int>, int> count;
  std::vector<std::pair<int, int>> edges;
  for (const WorkTriangle& t : bad)
    for (int e = 0; e < 3; ++e) {
      const int u = t.v[e], w = t.v[(e + 1) % 3];
      ++count[{std::min(u, w), std::max(u, w)}];
      edges.emplace_back(u, w);
    }
  std::vector<std::pair<int, int>> boundary;
  for (const auto& [u, w] : edges)
    if (count[{std::min(u, w), std::max(u, w)}] == 1) boundary.emplace_back(u, w);
  return boundary;
}
}  // namespace

std::vector<Triangle> delaunay_triangulation(std::span<const Point2> points) {
  const int n = static_cast<int>(points.size());
  if (n < 3) return {};
  for (const Point2& q : points)
    if (!std::isfinite(q.x) || !std::isfinite(q.y)) throw std::invalid_argument("delaunay: non-finite point");
  std::vector<Point2> p(points.begin(), points.end());
  // A super-triangle far outside every point, removed at the end.
  Box box{p[0].x, p[0].y, p[0].x, p[0].y};
  for (const Point2& q : p) box = merge(box, Box{q.x, q.y, q.x, q.y});
  const double span = std::max({box.x1 - box.x0, box.y1 - box.y0, 1.0}) * 100;
  const double cx = 0.5 * (box.x0 + box.x1), cy = 0.5 * (box.y0 + box.y1);
  p.push_back({cx - 2 * span, cy - span});
  p.push_back({cx + 2 * span, cy - span});
  p.push_back({cx, cy + 2 * span});
  std::vector<WorkTriangle> tris{make_triangle(p, n, n + 1, n + 2)};

  for (int i = 0; i < n; ++i) {
    bool duplicate = false;
    for (int j = 0; j < i && !duplicate; ++j) duplicate = p[j].x == p[i].x && p[j].y == p[i].y;
    if (duplicate) continue;
    std::vector<WorkTriangle> bad, keep;
    for (const WorkTriangle& t : tris) (in_circumcircle(t, p[i]) ? bad : keep).push_back(t);
    for (const auto& [u, w] : cavity_boundary(bad)) keep.push_back(make_triangle(p, u, w, i));
    tris = std::move(keep);
  }

  std::vector<Triangle> out;
  for (const WorkTriangle& t : tris) {
    if (t.v[0] >= n || t.v[1] >= n || t.v[2] >= n) continue;
    if (std::abs(cross(p[t.v[0]], p[t.v[1]], p[t.v[2]])) < 1e-9) continue;
    out.push_back({t.v[0], t.v[1], t.v[2]});
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Control points
// ---------------------------------------------------------------------------------------------
std::vector<Point2> frame_points(std::span<const double> frame136) {
  if (frame136.size() != static_cast<size_t>(kFrameDim)) throw std::invalid_argument("warp: a frame needs 136 values");
  std::vector<Point2> pts(kNumLandmarks);
  for (int i = 0; i < kNumLandmarks; ++i) pts[i] = {frame136[2 * i], frame136[2 * i + 1]};
  return pts;
}

std::array<Point2, 8> border_points(int width, int height, std::span<const Point2> a, std::span<const Point2> b,
                                    double margin) {
  double x0 = 0, y0 = 0, x1 = width - 1, y1 = height - 1;
  for (auto set : {a, b})
    for (const Point2& q : set) {
      x0 = std::min(x0, q.x), x1 = std::max(x1, q.x);
      y0 = std::min(y0, q.y), y1 = std::max(y1, q.y);
    }
  x0 -= margin, y0 -= margin, x1 += margin, y1 += margin;
  const double mx = 0.5 * (x0 + x1), my = 0.5 * (y0 + y1);
  return {{{x0, y0}, {mx, y0}, {x1, y0}, {x1, my}, {x1, y1}, {mx, y1}, {x0, y1}, {x0, my}}};
}

// ---------------------------------------------------------------------------------------------
// Warp
// ---------------------------------------------------------------------------------------------
PiecewiseAffineWarp::PiecewiseAffineWarp(std::span<const Point2> src, std::span<const Point2> dst, int width,
                                         int height)
    : width_(width), height_(height) {
  if (src.size() != dst.size() || src.size() < 3) throw std::invalid_argument("warp: need >= 3 corresponding points");
  if (width <= 0 || height <= 0) throw std::invalid_argument("warp: bad output size");
  triangles_ = delaunay_triangulation(dst);
  owner_.assign(static_cast<size_t>(width) * height, -1);
  for (size_t ti = 0; ti < triangles_.size(); ++ti) {
    const Triangle& t = triangles_[ti];
    const Point2 d0 = dst[t.a], d1 = dst[t.b], d2 = dst[t.c];
    const Point2 s0 = src[t.a], s1 = src[t.b], s2 = src[t.c];
    // Solve src = M dst + o from the three correspondences (dst triangle is non-degenerate).
    const double det = cross(d0, d1, d2);
    const double ax = d1.x - d0.x, ay = d1.y - d0.y, bx = d2.x - d0.x, by = d2.y - d0.y;
    // Inverse of [[ax, bx], [ay, by]] times source edge vectors.
    const double i00 = by / det, i01 = -bx / det, i10 = -ay / det, i11 = ax / det;
    const double ux = s1.x - s0.x, uy = s1.y - s0.y, vx = s2.x - s0.x, vy = s2.y - s0.y;
    Affine m;
    m.a = ux * i00 + vx * i10;
    m.b = ux * i01 + vx * i11;
    m.d = uy * i00 + vy * i10;
    m.e = uy * i01 + vy * i11;
    m.c = s0.x - m.a * d0.x - m.b * d0.y;
    m.f = s0.y - m.d * d0.x - m.e * d0.y;
    affines_.push_back(m);

    // Pixel centres inside the triangle (edges included, small tolerance: shared edges are
    // claimed by whichever triangle comes first, so no pixel is left out between two).
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({d0.x, d1.x, d2.x}))));
    const int x1 = std::min(width - 1, static_cast<int>(std::ceil(std::max({d0.x, d1.x, d2.x}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({d0.y, d1.y, d2.y}))));
    const int y1 = std::min(height - 1, static_cast<int>(std::ceil(std::max({d0.y, d1.y, d2.y}))));
    const double eps = -1e-9 * std::abs(det);
    const double sign = det > 0 ? 1 : -1;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const Point2 q{static_cast<double>(x), static_cast<double>(y)};
        if (sign * cross(d0, d1, q) < eps || sign * cross(d1, d2, q) < eps || sign * cross(d2, d0, q) < eps) continue;
        int& o = owner_[static_cast<size_t>(y) * width + x];
        if (o < 0) o = static_cast<int>(ti);
      }
  }
}

Point2 PiecewiseAffineWarp::source_of(int x, int y) const {
  const int t = owner_.at(static_cast<size_t>(y) * width_ + x);
  if (t < 0) return {static_cast<double>(x), static_cast<double>(y)};
  const Affine& m = affines_[t];
  return {m.a * x + m.b * y + m.c, m.d * x + m.e * y + m.f};
}

Image PiecewiseAffineWarp::apply(const Image& source) const {
  Image out(width_, height_);
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      const Point2 s = source_of(x, y);
      out.at(x, y) = source.sample(s.x, s.y);
    }
  return out;
}

Image warp_face(const Image& source, std::span<const double> src136, std::span<const double> dst136) {
  std::vector<Point2> src = frame_points(src136), dst = frame_points(dst136);
  const std::array<Point2, 8> border = border_points(source.width(), source.height(), src, dst);
  src.insert(src.end(), border.begin(), border.end());
  dst.insert(dst.end(), border.begin(), border.end());
  return PiecewiseAffineWarp(src, dst, source.width(), source.height()).apply(source);
}

}  // namespace suhmo::media
