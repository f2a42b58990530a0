// Composition of landmark sequences into frames, contact sheets and motion maps (see render.hpp).
#include "media/render.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace suhmo::media {

namespace {
std::string shape_string(const std::vector<size_t>& shape) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < shape.size(); ++i) s << (i ? ", " : "") << shape[i];
  s << "]";
  return s.str();
}

// Number of samples and frames for the accepted layouts; throws for anything else.
void layout(const std::vector<size_t>& shape, const std::string& name, size_t* samples, size_t* frames) {
  const size_t n = shape.size();
  if (n == 2 && shape[0] == kNumLandmarks && shape[1] == 2) {
    *samples = 1, *frames = 1;  // [68, 2]: a single face
  } else if (n == 2 && shape[1] == kFrameDim) {
    *samples = 1, *frames = shape[0];  // [T, 136]
  } else if (n == 3 && shape[1] == kNumLandmarks && shape[2] == 2) {
    *samples = 1, *frames = shape[0];  // [T, 68, 2]
  } else if (n == 4 && shape[2] == kNumLandmarks && shape[3] == 2) {
    *samples = shape[0], *frames = shape[1];  // [S, T, 68, 2]
  } else {
    throw std::runtime_error(name + ": shape " + shape_string(shape) +
                             " is not a landmark sequence ([T, 68, 2], [T, 136], [S, T, 68, 2] or [68, 2])");
  }
  if (*samples == 0 || *frames == 0) throw std::runtime_error(name + ": shape " + shape_string(shape) + " holds no frame");
}
}  // namespace

std::vector<TrackMatrix> samples_from_array(const data::NpyArray& array, const std::string& name) {
  size_t samples = 0, frames = 0;
  layout(array.shape, name, &samples, &frames);
  if (array.data.size() != samples * frames * kFrameDim)
    throw std::runtime_error(name + ": data size does not match shape " + shape_string(array.shape));
  std::vector<TrackMatrix> out(samples, TrackMatrix(frames, kFrameDim));
  for (size_t s = 0; s < samples; ++s)
    for (size_t t = 0; t < frames; ++t)
      for (int j = 0; j < kFrameDim; ++j) {
        const double v = array.data[(s * frames + t) * kFrameDim + j];
        if (!std::isfinite(v))
          throw std::runtime_error(name + ": non-finite coordinate (" + std::to_string(v) + ") at sample " +
                                   std::to_string(s) + ", frame " + std::to_string(t) + ", landmark " +
                                   std::to_string(j / 2));
        out[s](static_cast<Eigen::Index>(t), j) = v;
      }
  return out;
}

int contact_sheet_stride(int frames, int max_columns) {
  if (max_columns < 1) throw std::invalid_argument("contact sheet: max_columns must be >= 1");
  return std::max(1, (frames + max_columns - 1) / max_columns);
}

Renderer::Renderer(std::vector<TrackMatrix> samples, RenderOptions options)
    : samples_(std::move(samples)), opt_(std::move(options)) {
  if (samples_.empty() || samples_.front().rows() == 0) throw std::invalid_argument("Renderer: no frames");
  for (const TrackMatrix& s : samples_)
    if (s.rows() != samples_.front().rows() || s.cols() != kFrameDim)
      throw std::invalid_argument("Renderer: samples must all be T x 136");
  if (opt_.photo) {
    viewport_ = pixel_viewport(opt_.photo_scale);
  } else {
    Box box;
    for (const TrackMatrix& s : samples_) box = merge(box, bounding_box({s.data(), static_cast<size_t>(s.size())}));
    viewport_ = fit_viewport(box, opt_.panel_width, opt_.panel_height);
  }
}

Image Renderer::panel(int sample, int t) const {
  Image img = opt_.photo ? *opt_.photo : Image(opt_.panel_width, opt_.panel_height, opt_.background);
  const TrackMatrix& s = samples_.at(sample);
  draw_face(img, {s.row(t).data(), static_cast<size_t>(kFrameDim)}, viewport_, opt_.style);
  return img;
}

namespace {
// A counter on a contrasting box so it reads on photos and white backgrounds alike.
void label(Image& img, int x, int y, const std::string& text, int scale) {
  fill_rect(img, x, y, x + text_width(text, scale) + 2 * scale, y + 7 * scale, {0.15f, 0.15f, 0.15f});
  draw_text(img, x + scale, y + scale, text, kWhite, scale);
}
int label_scale(int panel_height) { return panel_height >= 192 ? 2 : 1; }
}  // namespace

Image Renderer::frame(int t) const {
  Image out(opt_.panel_width * samples(), opt_.panel_height, opt_.background);
  for (int s = 0; s < samples(); ++s) out.blit(panel(s, t), s * opt_.panel_width, 0);
  if (opt_.frame_counter && frames() > 1)
    label(out, 2, 2, std::to_string(t + 1) + "/" + std::to_string(frames()), label_scale(opt_.panel_height));
  return out;
}

Image Renderer::contact_sheet(int max_columns) const {
  const int stride = contact_sheet_stride(frames(), max_columns);
  const int columns = (frames() + stride - 1) / stride;
  Image out(opt_.panel_width * columns, opt_.panel_height * samples(), opt_.background);
  for (int s = 0; s < samples(); ++s)
    for (int c = 0; c < columns; ++c) {
      Image cell = panel(s, c * stride);
      if (opt_.frame_counter && frames() > 1) label(cell, 2, 2, std::to_string(c * stride), label_scale(opt_.panel_height));
      out.blit(cell, c * opt_.panel_width, s * opt_.panel_height);
    }
  // Thin separators so cells of similar faces do not merge visually.
  for (int c = 1; c < columns; ++c) fill_rect(out, c * opt_.panel_width, 0, c * opt_.panel_width + 1, out.height(), {0.7f, 0.7f, 0.7f});
  for (int s = 1; s < samples(); ++s) fill_rect(out, 0, s * opt_.panel_height, out.width(), s * opt_.panel_height + 1, {0.7f, 0.7f, 0.7f});
  return out;
}

Image Renderer::motion_map_panel(int sample, const MotionMapOptions& opt) const {
  return render_motion_map(samples_.at(sample), viewport_, opt_.panel_width, opt_.panel_height, opt,
                           std::max(1.0, opt_.style.line_width * 0.8));
}

Image Renderer::motion_maps(const MotionMapOptions& opt) const {
  Image out(opt_.panel_width * samples(), opt_.panel_height, kBlack);
  for (int s = 0; s < samples(); ++s) out.blit(motion_map_panel(s, opt), s * opt_.panel_width, 0);
  for (int s = 1; s < samples(); ++s) fill_rect(out, s * opt_.panel_width, 0, s * opt_.panel_width + 1, out.height(), {0.4f, 0.4f, 0.4f});
  return out;
}

}  // namespace suhmo::media
