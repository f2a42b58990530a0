// Image containers: compositing, blitting, bilinear sampling, 8-bit conversion.
#include "raster/image.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace suhmo::media {

Image::Image(int width, int height, Rgb fill) : width_(width), height_(height) {
  if (width < 0 || height < 0) throw std::invalid_argument("Image: negative size");
  pixels_.assign(static_cast<size_t>(width) * height, fill);
}

void Image::blend(int x, int y, Rgb c, float alpha) {
  if (!contains(x, y)) return;
  alpha = std::clamp(alpha, 0.f, 1.f);
  Rgb& p = at(x, y);
  p.r += alpha * (c.r - p.r);
  p.g += alpha * (c.g - p.g);
  p.b += alpha * (c.b - p.b);
}

void Image::fill(Rgb c) { std::fill(pixels_.begin(), pixels_.end(), c); }

void Image::blit(const Image& src, int x0, int y0) {
  for (int y = 0; y < src.height(); ++y)
    for (int x = 0; x < src.width(); ++x)
      if (contains(x0 + x, y0 + y)) at(x0 + x, y0 + y) = src.at(x, y);
}

Rgb Image::sample(double x, double y) const {
  if (empty()) return kBlack;
  x = std::clamp(x, 0.0, static_cast<double>(width_ - 1));
  y = std::clamp(y, 0.0, static_cast<double>(height_ - 1));
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, width_ - 1), y1 = std::min(y0 + 1, height_ - 1);
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  auto lerp = [](Rgb a, Rgb b, float t) { return Rgb{a.r + t * (b.r - a.r), a.g + t * (b.g - a.g), a.b + t * (b.b - a.b)}; };
  return lerp(lerp(at(x0, y0), at(x1, y0), fx), lerp(at(x0, y1), at(x1, y1), fx), fy);
}

std::vector<std::uint8_t> Image::to_rgb8() const {
  std::vector<std::uint8_t> out(pixels_.size() * 3);
  auto q = [](float v) { return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.f, 1.f) * 255.f)); };
  for (size_t i = 0; i < pixels_.size(); ++i) {
    out[3 * i] = q(pixels_[i].r);
    out[3 * i + 1] = q(pixels_[i].g);
    out[3 * i + 2] = q(pixels_[i].b);
  }
  return out;
}

Image Image::from_rgb8(const std::uint8_t* rgb, int width, int height) {
  Image img(width, height);
  for (size_t i = 0; i < img.pixels_.size(); ++i)
    img.pixels_[i] = {rgb[3 * i] / 255.f, rgb[3 * i + 1] / 255.f, rgb[3 * i + 2] / 255.f};
  return img;
}

Image resize_bilinear(const Image& src, int width, int height) {
  Image out(width, height);
  if (src.empty()) return out;
  // Align pixel centres (the same mapping as OpenCV's INTER_LINEAR): keeps a photo's landmark
  // coordinates consistent after scaling by width / src.width().
  const double sx = static_cast<double>(src.width()) / width, sy = static_cast<double>(src.height()) / height;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) out.at(x, y) = src.sample((x + 0.5) * sx - 0.5, (y + 0.5) * sy - 0.5);
  return out;
}

}  // namespace suhmo::media
