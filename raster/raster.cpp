// Rasterisation: anti-aliased display drawing, the metrics' binary dots, motion maps.
#include "raster/raster.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace suhmo::media {

// ---------------------------------------------------------------------------------------------
// Viewport
// ---------------------------------------------------------------------------------------------
Box bounding_box(std::span<const double> xy) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  Box b{inf, inf, -inf, -inf};
  for (size_t i = 0; i + 1 < xy.size(); i += 2) {
    if (!std::isfinite(xy[i]) || !std::isfinite(xy[i + 1])) continue;
    b.x0 = std::min(b.x0, xy[i]);
    b.x1 = std::max(b.x1, xy[i]);
    b.y0 = std::min(b.y0, xy[i + 1]);
    b.y1 = std::max(b.y1, xy[i + 1]);
  }
  return b;
}

Box merge(const Box& a, const Box& b) {
  if (!a.valid()) return b;
  if (!b.valid()) return a;
  return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}

Viewport fit_viewport(const Box& box, int width, int height, double margin) {
  if (!box.valid()) return {0, 0, 1, 0, 0};
  const double bw = box.x1 - box.x0, bh = box.y1 - box.y0;
  const double avail_w = width * (1 - 2 * margin), avail_h = height * (1 - 2 * margin);
  // A single point (or all points equal) has no extent: any finite scale will do.
  const double scale = std::max(bw, bh) < 1e-9 ? 1.0 : std::min(avail_w / std::max(bw, 1e-9), avail_h / std::max(bh, 1e-9));
  Viewport vp;
  vp.origin_x = 0.5 * (box.x0 + box.x1);
  vp.origin_y = 0.5 * (box.y0 + box.y1);
  vp.scale = scale;
  // Pixel centres run 0..width-1, so the panel centre is (width-1)/2.
  vp.offset_x = 0.5 * (width - 1);
  vp.offset_y = 0.5 * (height - 1);
  return vp;
}

Viewport pixel_viewport(double scale) { return {0, 0, scale, 0.5 * scale - 0.5, 0.5 * scale - 0.5}; }

// ---------------------------------------------------------------------------------------------
// Anti-aliased coverage
// ---------------------------------------------------------------------------------------------
namespace {

bool finite(Point2 p) { return std::isfinite(p.x) && std::isfinite(p.y); }

// Distance from (px, py) to segment ab.
double segment_distance(double px, double py, Point2 a, Point2 b) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double len2 = dx * dx + dy * dy;
  double t = len2 > 0 ? ((px - a.x) * dx + (py - a.y) * dy) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  const double ex = a.x + t * dx - px, ey = a.y + t * dy - py;
  return std::sqrt(ex * ex + ey * ey);
}

// Coverage of a pixel centre at distance d from a stroke of half-width `half`. Measured along
// the segment's minor axis (as in Xiaolin Wu's algorithm): `minor` = max(|dx|, |dy|) / length
// converts a perpendicular distance into a vertical (x-major) or horizontal (y-major) one.
// A 1-pixel linear ramp then sums to exactly width / minor per column (row), hence to
// length x width along the line whatever its angle.
float coverage_from_distance(double d, double half, double minor) {
  return static_cast<float>(std::clamp((half - d) / minor + 0.5, 0.0, 1.0));
}

// Thin strokes (< 1 px) cannot be represented by a 1-px ramp: their coverage is scaled down so
// the integrated ink stays proportional to the width.
void accumulate_segment(std::vector<float>& cov, int w, int h, Point2 a, Point2 b, double line_width) {
  const double half = 0.5 * std::max(line_width, 1.0);
  const float thin = static_cast<float>(std::min(line_width, 1.0));
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const double minor = len > 0 ? std::max(std::abs(b.x - a.x), std::abs(b.y - a.y)) / len : 1.0;
  const double reach = half / minor + 1.0;
  const int x0 = std::max(0, static_cast<int>(std::floor(std::min(a.x, b.x) - reach)));
  const int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max(a.x, b.x) + reach)));
  const int y0 = std::max(0, static_cast<int>(std::floor(std::min(a.y, b.y) - reach)));
  const int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max(a.y, b.y) + reach)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const float c = thin * coverage_from_distance(segment_distance(x, y, a, b), half, minor);
      float& dst = cov[static_cast<size_t>(y) * w + x];
      dst = std::max(dst, c);
    }
}

void composite(Image& img, const std::vector<float>& cov, Rgb colour, float opacity) {
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x) {
      const float c = cov[static_cast<size_t>(y) * img.width() + x];
      if (c > 0) img.blend(x, y, colour, c * opacity);
    }
}

}  // namespace

std::vector<float> polyline_coverage(int width, int height, std::span<const Point2> pts, bool closed,
                                     double line_width) {
  std::vector<float> cov(static_cast<size_t>(width) * height, 0.f);
  const size_t n = pts.size();
  if (n == 0 || width <= 0 || height <= 0) return cov;
  const size_t segments = closed && n > 2 ? n : n - 1;
  if (n == 1 && finite(pts[0])) accumulate_segment(cov, width, height, pts[0], pts[0], line_width);
  for (size_t i = 0; i < segments; ++i) {
    const Point2 a = pts[i], b = pts[(i + 1) % n];
    if (finite(a) && finite(b)) accumulate_segment(cov, width, height, a, b, line_width);
  }
  return cov;
}

void draw_polyline(Image& img, std::span<const Point2> pts, bool closed, Rgb colour, double width, float opacity) {
  composite(img, polyline_coverage(img.width(), img.height(), pts, closed, width), colour, opacity);
}

void draw_line(Image& img, Point2 a, Point2 b, Rgb colour, double width, float opacity) {
  const Point2 pts[2] = {a, b};
  draw_polyline(img, pts, false, colour, width, opacity);
}

void draw_splat(Image& img, Point2 p, Rgb colour, double radius, float opacity) {
  if (!finite(p)) return;
  const int x0 = static_cast<int>(std::floor(p.x - radius - 1)), x1 = static_cast<int>(std::ceil(p.x + radius + 1));
  const int y0 = static_cast<int>(std::floor(p.y - radius - 1)), y1 = static_cast<int>(std::ceil(p.y + radius + 1));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const double d = std::hypot(x - p.x, y - p.y);
      img.blend(x, y, colour, opacity * static_cast<float>(std::clamp(radius + 0.5 - d, 0.0, 1.0)));
    }
}

void fill_rect(Image& img, int x0, int y0, int x1, int y1, Rgb colour) {
  for (int y = std::max(0, y0); y < std::min(y1, img.height()); ++y)
    for (int x = std::max(0, x0); x < std::min(x1, img.width()); ++x) img.at(x, y) = colour;
}

// ---------------------------------------------------------------------------------------------
// Faces
// ---------------------------------------------------------------------------------------------
Rgb part_colour(const LandmarkGroup& g) {
  const std::string name = g.name;
  if (name == "jaw") return {0.f, 128 / 255.f, 0.f};                             // green
  if (name.ends_with("brow")) return {1.f, 165 / 255.f, 0.f};                    // orange
  if (name.starts_with("nose") || name.ends_with("nose")) return {0.f, 0.f, 1.f};  // blue
  if (name.ends_with("eye")) return {1.f, 0.f, 0.f};                             // red
  if (name == "outer_lip") return {128 / 255.f, 0.f, 128 / 255.f};               // purple
  if (name == "inner_lip") return {1.f, 192 / 255.f, 203 / 255.f};               // pink
  return {0.5f, 0.5f, 0.5f};
}

namespace {
std::vector<Point2> group_points(std::span<const double> frame136, const LandmarkGroup& g, const Viewport& vp) {
  std::vector<Point2> pts;
  for (int i = g.first; i <= g.last; ++i) pts.push_back({vp.px(frame136[2 * i]), vp.py(frame136[2 * i + 1])});
  return pts;
}
}  // namespace

void draw_face(Image& img, std::span<const double> frame136, const Viewport& vp, const FaceStyle& style) {
  if (frame136.size() < static_cast<size_t>(kFrameDim)) throw std::invalid_argument("draw_face: frame needs 136 values");
  for (const LandmarkGroup& g : kLandmarkGroups) {
    const std::vector<Point2> pts = group_points(frame136, g, vp);
    draw_polyline(img, pts, g.closed, part_colour(g), style.line_width, style.opacity);
    if (style.point_radius > 0)
      for (const Point2& p : pts) draw_splat(img, p, part_colour(g), style.point_radius, style.opacity);
  }
}

// ---------------------------------------------------------------------------------------------
// Tiny font: 3x5 glyphs, one row per 3-bit number (bit 2 = left column).
// ---------------------------------------------------------------------------------------------
namespace {
const std::array<std::uint8_t, 5>* glyph(char c) {
  static const std::array<std::array<std::uint8_t, 5>, 10> digits{{
      {7, 5, 5, 5, 7}, {2, 6, 2, 2, 7}, {7, 1, 7, 4, 7}, {7, 1, 7, 1, 7}, {5, 5, 7, 1, 1},
      {7, 4, 7, 1, 7}, {7, 4, 7, 5, 7}, {7, 1, 1, 1, 1}, {7, 5, 7, 5, 7}, {7, 5, 7, 1, 7},
  }};
  static const std::array<std::uint8_t, 5> colon{0, 2, 0, 2, 0}, slash{1, 1, 2, 4, 4}, dash{0, 0, 7, 0, 0},
      space{0, 0, 0, 0, 0};
  if (c >= '0' && c <= '9') return &digits[c - '0'];
  if (c == ':') return &colon;
  if (c == '/') return &slash;
  if (c == '-') return &dash;
  if (c == ' ') return &space;
  return nullptr;
}
}  // namespace

int text_width(const std::string& text, int scale) {
  int n = 0;
  for (char c : text) n += glyph(c) != nullptr;
  return n == 0 ? 0 : (4 * n - 1) * scale;
}

int draw_text(Image& img, int x, int y, const std::string& text, Rgb colour, int scale) {
  int cx = x;
  for (char c : text) {
    const auto* g = glyph(c);
    if (g == nullptr) continue;
    for (int row = 0; row < 5; ++row)
      for (int col = 0; col < 3; ++col)
        if ((*g)[row] & (4 >> col))
          fill_rect(img, cx + col * scale, y + row * scale, cx + (col + 1) * scale, y + (row + 1) * scale, colour);
    cx += 4 * scale;
  }
  return cx - x;
}

// ---------------------------------------------------------------------------------------------
// Metrics rasterisation
// ---------------------------------------------------------------------------------------------
namespace {
// Reference: (clamp(p, 0, 0.99) * res).long(), i.e. truncation toward zero of a non-negative value.
int dot_index(double v, int resolution) {
  return static_cast<int>(std::clamp(v, 0.0, 0.99) * resolution);
}

void set_dot(PlanarImage& img, int channel, double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) return;
  img.at(channel, dot_index(y, img.height), dot_index(x, img.width)) = 1.f;
}

int region_of(int landmark) { return landmark <= 16 ? 0 : landmark <= 47 ? 1 : 2; }

void check_resolution(int resolution) {
  if (resolution <= 0) throw std::invalid_argument("rasterise: resolution must be positive");
}
}  // namespace

PlanarImage rasterise_gray(std::span<const double> frame, int resolution) {
  check_resolution(resolution);
  PlanarImage img(1, resolution, resolution);
  for (size_t i = 0; i + 1 < frame.size(); i += 2) set_dot(img, 0, frame[i], frame[i + 1]);
  return img;
}

PlanarImage rasterise_regions(std::span<const double> frame136, int resolution) {
  check_resolution(resolution);
  if (frame136.size() != static_cast<size_t>(kFrameDim))
    throw std::invalid_argument("rasterise_regions: a frame needs 136 values");
  PlanarImage img(3, resolution, resolution);
  for (int i = 0; i < kNumLandmarks; ++i) set_dot(img, region_of(i), frame136[2 * i], frame136[2 * i + 1]);
  return img;
}

std::vector<double> motion_weights(int frames, const MotionMapOptions& opt) {
  if (frames <= 0) return {};
  std::vector<double> w(frames);
  for (int k = 0; k < frames; ++k) {
    if (opt.weighting == MotionWeighting::kLinear)
      w[k] = frames == 1 ? 0.2 : 0.2 + 0.6 * k / (frames - 1);  // numpy linspace(0.2, 0.8, T)
    else
      w[k] = std::pow(opt.ema_decay, frames - 1 - k);
  }
  double sum = 0;
  for (double v : w) sum += v;
  for (double& v : w) v /= sum;
  return w;
}

PlanarImage motion_map(const TrackMatrix& seq, int resolution, const MotionMapOptions& opt) {
  if (seq.cols() != kFrameDim) throw std::invalid_argument("motion_map: sequence must be T x 136");
  if (opt.weighting == MotionWeighting::kEma && !(opt.ema_decay > 0 && opt.ema_decay <= 1))
    throw std::invalid_argument("motion_map: ema_decay must be in (0, 1]");
  const std::vector<double> w = motion_weights(static_cast<int>(seq.rows()), opt);
  PlanarImage map(opt.regions ? 3 : 1, resolution, resolution);
  for (Eigen::Index t = 0; t < seq.rows(); ++t) {
    const std::span<const double> frame(seq.row(t).data(), kFrameDim);
    const PlanarImage dots = opt.regions ? rasterise_regions(frame, resolution) : rasterise_gray(frame, resolution);
    for (size_t i = 0; i < map.data.size(); ++i) map.data[i] += static_cast<float>(w[t]) * dots.data[i];
  }
  return map;
}

Image render_motion_map(const TrackMatrix& seq, const Viewport& vp, int width, int height, const MotionMapOptions& opt,
                        double line_width) {
  if (seq.cols() != kFrameDim) throw std::invalid_argument("render_motion_map: sequence must be T x 136");
  const std::vector<double> w = motion_weights(static_cast<int>(seq.rows()), opt);
  Image out(width, height, kBlack);
  if (w.empty()) return out;
  const double w_last = w.back();
  for (Eigen::Index t = 0; t < seq.rows(); ++t) {
    const float brightness = static_cast<float>(w[t] / w_last);
    const std::span<const double> frame(seq.row(t).data(), kFrameDim);
    for (const LandmarkGroup& g : kLandmarkGroups) {
      const std::vector<float> cov = polyline_coverage(width, height, group_points(frame, g, vp), g.closed, line_width);
      const Rgb c = part_colour(g);
      for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
          const float a = cov[static_cast<size_t>(y) * width + x] * brightness;
          if (a <= 0) continue;
          Rgb& p = out.at(x, y);
          p = {std::max(p.r, a * c.r), std::max(p.g, a * c.g), std::max(p.b, a * c.b)};
        }
    }
  }
  return out;
}

}  // namespace suhmo::media
