// Photo animation by a fixed-mesh piecewise-affine warp with fold prevention (see animate.hpp).
#include "media/animate.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "media/render.hpp"


namespace suhmo::media {

namespace {

double cross(Point2 o, Point2 a, Point2 b) { return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x); }

std::vector<Point2> finite_points(std::span<const double> frame136, const char* what) {
  std::vector<Point2> p = frame_points(frame136);
  for (const Point2& q : p)
    if (!std::isfinite(q.x) || !std::isfinite(q.y)) throw std::invalid_argument(std::string(what) + ": non-finite landmark");
  return p;
}

// Same counter style as the renderer's: white digits on a dark box.
void label(Image& img, const std::string& text, int scale) {
  fill_rect(img, 2, 2, 2 + text_width(text, scale) + 2 * scale, 2 + 7 * scale, {0.15f, 0.15f, 0.15f});
  draw_text(img, 2 + scale, 2 + scale, text, kWhite, scale);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// FaceMeshWarp
// ---------------------------------------------------------------------------------------------
FaceMeshWarp::FaceMeshWarp(Image photo, std::span<const double> reference136, std::span<const Point2> extent)
    : photo_(std::move(photo)) {
  if (photo_.empty()) throw std::invalid_argument("FaceMeshWarp: empty photo");
  reference_ = finite_points(reference136, "FaceMeshWarp reference");
  std::vector<Point2> ext;
  for (const Point2& q : extent)
    if (std::isfinite(q.x) && std::isfinite(q.y)) ext.push_back(q);
  const std::array<Point2, 8> border = border_points(photo_.width(), photo_.height(), reference_, ext);
  border_.assign(border.begin(), border.end());
  reference_.insert(reference_.end(), border_.begin(), border_.end());
  triangles_ = delaunay_triangulation(reference_);
  if (triangles_.empty()) throw std::invalid_argument("FaceMeshWarp: the reference landmarks are degenerate");
  for (const Triangle& t : triangles_) reference_area_.push_back(cross(reference_[t.a], reference_[t.b], reference_[t.c]));
}

std::vector<Point2> FaceMeshWarp::destination(std::span<const double> frame136) const {
  std::vector<Point2> d = finite_points(frame136, "FaceMeshWarp frame");
  d.insert(d.end(), border_.begin(), border_.end());
  return d;
}

int FaceMeshWarp::count_folds(const std::vector<Point2>& d, double min_area_ratio, std::vector<unsigned char>* offending) const {
  int n = 0;
  for (size_t i = 0; i < triangles_.size(); ++i) {
    const Triangle& t = triangles_[i];
    if (cross(d[t.a], d[t.b], d[t.c]) > std::max(1e-9, min_area_ratio * reference_area_[i])) continue;
    ++n;
    if (offending != nullptr)
      for (int v : {t.a, t.b, t.c})
        if (v < kNumLandmarks) (*offending)[v] = 1;  // border points are fixed
  }
  return n;
}

int FaceMeshWarp::folded_triangles(std::span<const double> frame136) const { return count_folds(destination(frame136), 0, nullptr); }

namespace {

// Least-squares similarity (scale, rotation, translation; no reflection) taking `from` onto `to`
// (the first `n` points of each), applied to every point of `from`.
std::vector<Point2> similarity_image(const std::vector<Point2>& from, const std::vector<Point2>& to, int n) {
  double fx = 0, fy = 0, tx = 0, ty = 0;
  for (int i = 0; i < n; ++i) fx += from[i].x, fy += from[i].y, tx += to[i].x, ty += to[i].y;
  fx /= n, fy /= n, tx /= n, ty /= n;
  double a = 0, b = 0, norm = 0;  // to - tc ~ [a -b; b a] (from - fc)
  for (int i = 0; i < n; ++i) {
    const double px = from[i].x - fx, py = from[i].y - fy, qx = to[i].x - tx, qy = to[i].y - ty;
    a += px * qx + py * qy;
    b += px * qy - py * qx;
    norm += px * px + py * py;
  }
  a /= norm, b /= norm;
  std::vector<Point2> out(from.size());
  for (size_t i = 0; i < from.size(); ++i) {
    const double px = from[i].x - fx, py = from[i].y - fy;
    out[i] = {tx + a * px - b * py, ty + b * px + a * py};
  }
  return out;
}

}  // namespace

std::vector<Point2> FaceMeshWarp::fold_free_destination(std::span<const double> frame136, FoldReport* report) const {
  const std::vector<Point2> requested = destination(frame136);
  std::vector<Point2> d = requested;
  std::vector<unsigned char> offending(d.size(), 0);
  const int requested_folds = count_folds(d, 0, nullptr);
  // Stage 1 pulls offending vertices towards the rigidly moved reference face (its triangles
  // keep their orientation), stage 2 towards the reference itself (for a rigid motion that
  // folds against the fixed border); each step keeps 60 % of the remaining offset, and 40
  // steps leave 1e-9 of it. Stage 3 snaps what is left onto the reference: a triangle whose
  // landmarks all sit at the reference is the reference triangle, so it ends with no fold.
  const std::vector<Point2> rigid = similarity_image(reference_, requested, kNumLandmarks);
  for (const std::vector<Point2>* target : {&rigid, &reference_})
    for (int step = 0; step < 40; ++step) {
      std::fill(offending.begin(), offending.end(), 0);
      if (count_folds(d, kMinAreaRatio, &offending) == 0) break;
      for (int v = 0; v < kNumLandmarks; ++v)
        if (offending[v]) d[v] = {(*target)[v].x + 0.6 * (d[v].x - (*target)[v].x), (*target)[v].y + 0.6 * (d[v].y - (*target)[v].y)};
    }
  for (int step = 0; step <= kNumLandmarks; ++step) {
    std::fill(offending.begin(), offending.end(), 0);
    if (count_folds(d, kMinAreaRatio, &offending) == 0) break;
    for (int v = 0; v < kNumLandmarks; ++v)
      if (offending[v]) d[v] = reference_[v];
  }
  if (report != nullptr) {
    *report = FoldReport{};
    report->requested_folds = requested_folds;
    report->folds = count_folds(d, 0, nullptr);
    for (int v = 0; v < kNumLandmarks; ++v) {
      const double shift = std::hypot(d[v].x - requested[v].x, d[v].y - requested[v].y);
      if (shift > 1e-6) ++report->moved_points;
      report->max_shift = std::max(report->max_shift, shift);
    }
  }
  return d;
}

Image FaceMeshWarp::warp(std::span<const double> frame136, bool prevent_folds, FoldReport* report) const {
  if (prevent_folds) return warp_points(fold_free_destination(frame136, report));
  std::vector<Point2> d = destination(frame136);
  if (report != nullptr) {
    *report = FoldReport{};
    report->requested_folds = report->folds = count_folds(d, 0, nullptr);
  }
  return warp_points(d);
}

Image FaceMeshWarp::warp_points(const std::vector<Point2>& dst) const {
  const std::vector<Point2>& src = reference_;
  const int w = photo_.width(), h = photo_.height();
  Image out(w, h);
  std::vector<unsigned char> done(static_cast<size_t>(w) * h, 0);
  // Two passes: triangles that keep their orientation first, folded ones only fill what is left,
  // so a fold shows the front-facing texture where the two overlap.
  for (int pass = 0; pass < 2; ++pass)
    for (const Triangle& t : triangles_) {
      const Point2 d0 = dst[t.a], d1 = dst[t.b], d2 = dst[t.c];
      const double det = cross(d0, d1, d2);
      if (std::abs(det) < 1e-9 || (det > 0) != (pass == 0)) continue;
      const Point2 s0 = src[t.a], s1 = src[t.b], s2 = src[t.c];
      // src = M (q - d0) + s0, M = [u v] [a b]^-1 with a, b the destination edge vectors.
      const double ax = d1.x - d0.x, ay = d1.y - d0.y, bx = d2.x - d0.x, by = d2.y - d0.y;
      const double i00 = by / det, i01 = -bx / det, i10 = -ay / det, i11 = ax / det;
      const double ux = s1.x - s0.x, uy = s1.y - s0.y, vx = s2.x - s0.x, vy = s2.y - s0.y;
      const double m00 = ux * i00 + vx * i10, m01 = ux * i01 + vx * i11;
      const double m10 = uy * i00 + vy * i10, m11 = uy * i01 + vy * i11;
      const int x0 = std::max(0, static_cast<int>(std::floor(std::min({d0.x, d1.x, d2.x}))));
      const int x1 = std::min(w - 1, static_cast<int>(std::ceil(std::max({d0.x, d1.x, d2.x}))));
      const int y0 = std::max(0, static_cast<int>(std::floor(std::min({d0.y, d1.y, d2.y}))));
      const int y1 = std::min(h - 1, static_cast<int>(std::ceil(std::max({d0.y, d1.y, d2.y}))));
      const double sign = det > 0 ? 1 : -1, eps = -1e-9 * std::abs(det);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          unsigned char& dn = done[static_cast<size_t>(y) * w + x];
          if (dn) continue;
          const Point2 q{static_cast<double>(x), static_cast<double>(y)};
          if (sign * cross(d0, d1, q) < eps || sign * cross(d1, d2, q) < eps || sign * cross(d2, d0, q) < eps) continue;
          const double qx = q.x - d0.x, qy = q.y - d0.y;
          out.at(x, y) = photo_.sample(s0.x + m00 * qx + m01 * qy, s0.y + m10 * qx + m11 * qy);
          dn = 1;
        }
    }
  // Pixels no triangle reached (only possible where the mesh degenerated) keep the photo.
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (!done[static_cast<size_t>(y) * w + x]) out.at(x, y) = photo_.at(x, y);
  return out;
}

// ---------------------------------------------------------------------------------------------
// PhotoAnimation
// ---------------------------------------------------------------------------------------------
namespace {

double panel_scale(const Image& photo, int max_side) {
  const int side = std::max(photo.width(), photo.height());
  return max_side > 0 && side > max_side ? static_cast<double>(max_side) / side : 1.0;
}

// Photo pixels -> panel pixels of a centre-aligned resize by `s` (pixel_viewport's mapping).
TrackMatrix to_panel(const TrackMatrix& m, double s) {
  if (s == 1.0) return m;
  return ((m.array() + 0.5) * s - 0.5).matrix();
}

std::vector<Point2> all_points(const std::vector<TrackMatrix>& tracks) {
  std::vector<Point2> p;
  for (const TrackMatrix& m : tracks)
    for (Eigen::Index t = 0; t < m.rows(); ++t)
      for (int i = 0; i < kNumLandmarks; ++i) p.push_back({m(t, 2 * i), m(t, 2 * i + 1)});
  return p;
}

Image resized(const Image& photo, double s) {
  if (s == 1.0) return photo;
  return resize_bilinear(photo, std::max(1, static_cast<int>(std::lround(photo.width() * s))),
                         std::max(1, static_cast<int>(std::lround(photo.height() * s))));
}

std::vector<TrackMatrix> checked_tracks(const std::vector<TrackMatrix>& tracks, double s) {
  if (tracks.empty()) throw std::invalid_argument("PhotoAnimation: no tracks");
  std::vector<TrackMatrix> out;
  for (const TrackMatrix& m : tracks) {
    if (m.cols() != kFrameDim || m.rows() < 1 || m.rows() != tracks.front().rows())
      throw std::invalid_argument("PhotoAnimation: tracks must all be T x 136 with the same T >= 1");
    if (!m.allFinite()) throw std::invalid_argument("PhotoAnimation: a track has non-finite landmarks");
    out.push_back(to_panel(m, s));
  }
  return out;
}

Eigen::RowVectorXd reference_row(std::span<const double> r) {
  if (r.size() != static_cast<size_t>(kFrameDim)) throw std::invalid_argument("PhotoAnimation: the reference needs 136 values");
  Eigen::RowVectorXd v(kFrameDim);
  for (int i = 0; i < kFrameDim; ++i) v[i] = r[i];
  return v;
}

}  // namespace

PhotoAnimation::PhotoAnimation(const Image& photo, std::span<const double> reference136,
                               const std::vector<TrackMatrix>& tracks, PhotoAnimationOptions options)
    : tracks_(checked_tracks(tracks, panel_scale(photo, options.max_side))),
      opt_(options),
      scale_(panel_scale(photo, options.max_side)),
      warp_(resized(photo, scale_),
            [&] {
              const Eigen::RowVectorXd r = to_panel(TrackMatrix(reference_row(reference136)), scale_).row(0);
              return std::vector<double>(r.data(), r.data() + kFrameDim);
            }(),
            all_points(tracks_)) {}

Image PhotoAnimation::panel(int sample, int t, FoldReport* folds) const {
  if (sample < 0 || sample >= samples() || t < 0 || t >= frames()) throw std::out_of_range("PhotoAnimation::panel: out of range");
  const std::span<const double> f(tracks_[sample].row(t).data(), static_cast<size_t>(kFrameDim));
  Image p = warp_.warp(f, opt_.prevent_folds, folds);
  if (opt_.draw_landmarks) draw_face(p, f, pixel_viewport(1.0), FaceStyle{std::max(1.0, panel_height() / 256.0), 0, 0.8f});
  return p;
}

std::vector<FoldReport> PhotoAnimation::folds(int t) const {
  if (t < 0 || t >= frames()) throw std::out_of_range("PhotoAnimation::folds: t out of range");
  std::vector<FoldReport> r(samples());
  for (int s = 0; s < samples(); ++s) {
    const std::span<const double> f(tracks_[s].row(t).data(), static_cast<size_t>(kFrameDim));
    if (opt_.prevent_folds) {
      warp_.fold_free_destination(f, &r[s]);
    } else {
      r[s].requested_folds = r[s].folds = warp_.folded_triangles(f);
    }
  }
  return r;
}

Image PhotoAnimation::strip(int max_columns) const {
  const int stride = contact_sheet_stride(frames(), max_columns);
  const int columns = (frames() + stride - 1) / stride, pw = panel_width(), ph = panel_height();
  Image out(pw * columns, ph * samples(), kWhite);
  for (int s = 0; s < samples(); ++s)
    for (int c = 0; c < columns; ++c) {
      Image cell = panel(s, c * stride);
      if (opt_.frame_counter) label(cell, std::to_string(c * stride), ph >= 192 ? 2 : 1);
      out.blit(cell, c * pw, s * ph);
    }
  for (int c = 1; c < columns; ++c) fill_rect(out, c * pw, 0, c * pw + 1, out.height(), kWhite);
  for (int s = 1; s < samples(); ++s) fill_rect(out, 0, s * ph, out.width(), s * ph + 1, kWhite);
  return out;
}

Image PhotoAnimation::frame(int t, std::vector<FoldReport>* folds) const {
  if (t < 0 || t >= frames()) throw std::out_of_range("PhotoAnimation::frame: t out of range");
  const int pw = panel_width(), ph = panel_height();
  const FaceStyle style{std::max(1.0, ph / 256.0), 0, 0.8f};
  Image out(width(), ph);
  int at = 0;
  if (opt_.compare) {
    Image still_panel = warp_.photo();
    if (opt_.draw_landmarks) {
      std::vector<double> ref;
      for (int i = 0; i < kNumLandmarks; ++i) ref.push_back(warp_.reference_points()[i].x), ref.push_back(warp_.reference_points()[i].y);
      draw_face(still_panel, ref, pixel_viewport(1.0), style);
    }
    out.blit(still_panel, 0, 0);
    at = 1;
  }
  if (folds != nullptr) folds->assign(samples(), FoldReport{});
  for (int s = 0; s < samples(); ++s, ++at) {
    out.blit(panel(s, t, folds != nullptr ? &(*folds)[s] : nullptr), at * pw, 0);
    if (at > 0) fill_rect(out, at * pw, 0, at * pw + 1, ph, kWhite);
  }
  if (opt_.frame_counter && frames() > 1) label(out, std::to_string(t + 1) + "/" + std::to_string(frames()), ph >= 192 ? 2 : 1);
  return out;
}

}  // namespace suhmo::media
