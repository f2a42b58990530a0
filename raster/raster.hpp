// Rasterisation of 68-point landmark frames.
//
// Two independent families live here:
//  * Display drawing (anti-aliased): lines with a configurable width and point splats, using
//    distance-based coverage (a 1-pixel linear ramp at the stroke edge, with the distance taken
//    along the line's minor axis as in Xiaolin Wu's algorithm), which integrates to
//    length x width along a line at any angle. A face is drawn as one polyline per facial part
//    in the authors' colour scheme (jaw green, brows orange, nose blue, eyes red, outer lip
//    purple, inner lip pink; reference `imagify`). A Viewport maps landmark coordinates to pixels.
//  * Metrics rasterisation (deterministic, binary dots, reference `fast_seq2img`, spec §7):
//    normalised points are clamped to [0, 0.99], scaled by the resolution and truncated; the
//    single pixel of each landmark is set to 1. `motion_map` sums weighted per-frame
//    rasterisations (t-FID). metrics/ calls these, so their output must never change silently.
//
// raster/ sits below media/ and metrics/ so that both can use it without metrics depending on
// media; the types keep media's namespace, the one the rest of the program knows them by.
#pragma once

#include <array>
#include <span>
#include <string>
#include <vector>

#include "data/landmarks.hpp"
#include "raster/image.hpp"

namespace suhmo::media {

// ---------------------------------------------------------------------------------------------
// Viewport: landmark coordinates -> pixel coordinates (pixel = (p - origin) * scale + offset)
// ---------------------------------------------------------------------------------------------
struct Box {
  double x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // inclusive extent of the points; default: empty (invalid)
  bool valid() const { return x1 >= x0 && y1 >= y0; }
};

/// Bounding box of the finite (x, y) pairs of `xy` (interleaved); invalid (x1 < x0) if none is finite.
Box bounding_box(std::span<const double> xy);
Box merge(const Box& a, const Box& b);

struct Viewport {
  double origin_x = 0, origin_y = 0, scale = 1, offset_x = 0, offset_y = 0;
  double px(double x) const { return (x - origin_x) * scale + offset_x; }
  double py(double y) const { return (y - origin_y) * scale + offset_y; }
};

/// Fits `box` into a width x height panel, keeping the aspect ratio and centring it, with
/// `margin` (fraction of the panel) left free on each side. A degenerate box (one point) is
/// given a unit extent so the scale stays finite.
Viewport fit_viewport(const Box& box, int width, int height, double margin = 0.08);
/// Coordinates already in pixels of an image that was resized by `scale` with centre-aligned
/// sampling (resize_bilinear): the photo-overlay case.
Viewport pixel_viewport(double scale = 1.0);

// ---------------------------------------------------------------------------------------------
// Anti-aliased drawing
// ---------------------------------------------------------------------------------------------
struct Point2 {
  double x = 0, y = 0;
};

/// Draws a polyline (closed: last point joined to the first) of `width` pixels. Coverage is the
/// maximum over its segments, then composited once, so joints are not darkened twice.
/// Non-finite points break the line (the segments touching them are skipped).
void draw_polyline(Image& img, std::span<const Point2> pts, bool closed, Rgb colour, double width = 1.5,
                   float opacity = 1.f);
void draw_line(Image& img, Point2 a, Point2 b, Rgb colour, double width = 1.5, float opacity = 1.f);
/// Anti-aliased filled disc of `radius` pixels centred at p.
void draw_splat(Image& img, Point2 p, Rgb colour, double radius = 1.5, float opacity = 1.f);
void fill_rect(Image& img, int x0, int y0, int x1, int y1, Rgb colour);  // [x0, x1) x [y0, y1)

/// Per-pixel coverage of a polyline, before compositing (the building block of draw_polyline,
/// exposed for tests and for the motion-map display). Same size as the image it is meant for.
std::vector<float> polyline_coverage(int width, int height, std::span<const Point2> pts, bool closed,
                                     double line_width);

/// The authors' part colours (matplotlib named colours).
Rgb part_colour(const LandmarkGroup& g);

struct FaceStyle {
  double line_width = 1.5;
  double point_radius = 0.0;  // > 0: also splat every landmark
  float opacity = 1.f;
};

/// Draws one frame (136 values x0,y0,...,x67,y67) through `vp`.
void draw_face(Image& img, std::span<const double> frame136, const Viewport& vp, const FaceStyle& style = {});

/// Tiny built-in 3x5 font for frame counters: digits, ':', '/', '-', ' ' (others are skipped).
/// `scale` multiplies the glyph pixels; returns the advance width in pixels.
int draw_text(Image& img, int x, int y, const std::string& text, Rgb colour, int scale = 2);
int text_width(const std::string& text, int scale = 2);

// ---------------------------------------------------------------------------------------------
// Metrics rasterisation (reference fast_seq2img) and motion maps
// ---------------------------------------------------------------------------------------------
/// Binary dots of all points of one frame in one channel. `frame` is interleaved x,y in
/// normalised [0, 1] coordinates (clamped to [0, 0.99], times `resolution`, truncated);
/// non-finite points are skipped.
PlanarImage rasterise_gray(std::span<const double> frame, int resolution);

/// The reference's 3-channel rasterisation of a 68-point frame: channel 0 = jaw (0-16),
/// 1 = brows, nose and eyes (17-47), 2 = mouth (48-67). Same dot rule as rasterise_gray.
PlanarImage rasterise_regions(std::span<const double> frame136, int resolution);

enum class MotionWeighting {
  kEma,     // paper §4.2: exponential moving average centred on the last frame
  kLinear,  // reference code: linspace(0.2, 0.8, T), normalised
};

struct MotionMapOptions {
  MotionWeighting weighting = MotionWeighting::kEma;
  /// EMA: frame k of T gets weight proportional to decay^(T-1-k). The default halves the
  /// weight every 8 frames (decay = 0.5^(1/8) ~ 0.917).
  double ema_decay = 0.91700404320467122;
  bool regions = true;  // 3-channel region rasterisation (metrics); false: one gray channel
};

/// Normalised (sum to 1) per-frame weights, increasing toward the last frame.
std::vector<double> motion_weights(int frames, const MotionMapOptions& opt = {});

/// Sum over frames of weight_k * rasterisation(frame k); `seq` is T x 136 in normalised coords.
PlanarImage motion_map(const TrackMatrix& seq, int resolution, const MotionMapOptions& opt = {});

/// Display version (Figure 3 style): every frame drawn as anti-aliased coloured lines on black,
/// brightness proportional to its weight relative to the last frame's, composited by per-pixel
/// maximum, so brighter = more recent and a still face gives one sharp drawing.
Image render_motion_map(const TrackMatrix& seq, const Viewport& vp, int width, int height,
                        const MotionMapOptions& opt = {}, double line_width = 1.2);

}  // namespace suhmo::media
