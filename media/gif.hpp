// Animated GIF writer on giflib 5.2 (Debian libgif-dev).
//
// Colours are quantised to a fixed 256-entry palette: the 6x7x6 RGB cube (green gets the extra
// level: the eye is most sensitive to it) plus the 4 greys the cube lacks. A fixed palette
// keeps frames consistent (no flicker between per-frame palettes) and suits line drawings,
// whose colours are few; photos get visible banding, which is acceptable for previews.
// The file loops forever (NETSCAPE2.0 extension) and each frame shows for `delay_cs`
// hundredths of a second (4 = 25 fps). Written to a temp name, renamed by close().
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "raster/image.hpp"

namespace suhmo::media {

/// Index of the palette entry closest to `c` (the cube's per-channel rounding, or a grey).
std::uint8_t palette_index(Rgb c);
/// The fixed palette, 256 x RGB8.
const std::array<std::array<std::uint8_t, 3>, 256>& gif_palette();

/// Frame delay in GIF units (1/100 s) for a frame rate, at least 2 (browsers clamp smaller ones).
int gif_delay_for_fps(double fps);

class GifWriter {
 public:
  /// Opens `path` for frames of width x height; throws std::runtime_error naming the file.
  GifWriter(const std::string& path, int width, int height, int delay_cs = 4, bool loop = true);
  ~GifWriter();  // without close(): abandons the file (temp removed)
  GifWriter(const GifWriter&) = delete;
  GifWriter& operator=(const GifWriter&) = delete;

  /// Appends a frame; it must have the size given to the constructor.
  void add_frame(const Image& frame);
  /// Finishes the file and moves it to its final name.
  void close();
  int frames() const { return frames_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int width_, height_, delay_cs_, frames_ = 0;
};

}  // namespace suhmo::media
