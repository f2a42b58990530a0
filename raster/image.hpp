// Image containers used by the rasteriser, the image/GIF writers and the warp.
//
// `Image` is an interleaved RGB float image with values in [0, 1] (display values, no gamma
// handling: the drawings are line art, and PNG/GIF store the same 8-bit values). `PlanarImage`
// is a channel-major float image (C x H x W), the layout the metrics feed to their networks.
// Pixel (x, y) has its centre at the continuous coordinate (x, y), dlib's convention, so
// landmark coordinates in source-video pixels need no half-pixel shift.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace suhmo::media {

struct Rgb {
  float r = 0, g = 0, b = 0;
};

constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kWhite{1, 1, 1};

class Image {
 public:
  Image() = default;
  Image(int width, int height, Rgb fill = kBlack);

  int width() const { return width_; }
  int height() const { return height_; }
  bool empty() const { return width_ == 0 || height_ == 0; }
  bool contains(int x, int y) const { return x >= 0 && y >= 0 && x < width_ && y < height_; }

  Rgb& at(int x, int y) { return pixels_[static_cast<size_t>(y) * width_ + x]; }
  const Rgb& at(int x, int y) const { return pixels_[static_cast<size_t>(y) * width_ + x]; }

  /// Alpha-composites `c` over pixel (x, y) with opacity `alpha` (clamped to [0, 1]); pixels
  /// outside the image are ignored, so callers can draw shapes that leave the frame.
  void blend(int x, int y, Rgb c, float alpha);
  void fill(Rgb c);
  /// Copies `src` with its top-left corner at (x0, y0), clipping at the borders.
  void blit(const Image& src, int x0, int y0);
  /// Bilinear sample at continuous (x, y) with clamp-to-edge addressing.
  Rgb sample(double x, double y) const;

  /// 8-bit interleaved RGB (rounded, clamped), the form PNG/GIF writers take.
  std::vector<std::uint8_t> to_rgb8() const;
  static Image from_rgb8(const std::uint8_t* rgb, int width, int height);

 private:
  int width_ = 0, height_ = 0;
  std::vector<Rgb> pixels_;
};

/// Channel-major float image: value(c, y, x) = data[(c * height + y) * width + x].
struct PlanarImage {
  int channels = 0, height = 0, width = 0;
  std::vector<float> data;

  PlanarImage() = default;
  PlanarImage(int c, int h, int w) : channels(c), height(h), width(w), data(static_cast<size_t>(c) * h * w, 0.f) {}
  float& at(int c, int y, int x) { return data[(static_cast<size_t>(c) * height + y) * width + x]; }
  float at(int c, int y, int x) const { return data[(static_cast<size_t>(c) * height + y) * width + x]; }
};

/// Resizes with bilinear sampling (used to fit background photos to the panel size).
Image resize_bilinear(const Image& src, int width, int height);

}  // namespace suhmo::media
