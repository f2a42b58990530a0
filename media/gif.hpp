// Animated GIF writer on giflib 5.2 (Debian libgif-dev).
//
// Two ways to pick the 256 colours, chosen from the first frame (GifColours::kAuto):
//  * line drawings (the landmark renders) keep a fixed palette: the 6x7x6 RGB cube (green gets
//    the extra level: the eye is most sensitive to it) plus the 4 greys the cube lacks, each
//    pixel mapped to its nearest entry, so the drawings' flat colours stay exact and flat;
//  * photographs (a warped photo, a render on a --background photo) get one global adaptive
//    palette, median cut over the first frame (media/palette.hpp), with Floyd-Steinberg
//    dithering. The frames of such an animation show the same photo, so one palette serves all
//    of them and nothing flickers between frames.
// The first frame is a photograph when the fixed palette reproduces it below
// kLineDrawingMinPsnrDb (line drawings score far above it: few colours on a white background).
// After the first frame only the rectangle that changed is stored, and with the adaptive palette
// its unchanged pixels are transparent, so a still background costs almost nothing.
// The file loops forever (NETSCAPE2.0 extension) and each frame shows for `delay_cs`
// hundredths of a second (4 = 25 fps). Written to a temp name, renamed by close().
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "raster/image.hpp"

namespace suhmo::media {

enum class GifColours { kAuto, kFixed, kAdaptive };

/// Fixed-palette PSNR (dB) of the first frame at or above which it counts as a line drawing.
constexpr double kLineDrawingMinPsnrDb = 35.0;

/// The largest GIF the commands write, in pixels x frames (width * height * frames): 2^28, e.g.
/// 512 x 512 x 1024 frames. GIFs store every changed pixel with a 256-colour index and browsers
/// hold the decoded frames in memory; longer or larger animations belong in an .mp4.
constexpr long long kMaxGifPixelFrames = 1LL << 28;
/// Throws std::runtime_error naming `path` when width x height x frames exceeds kMaxGifPixelFrames.
void check_gif_size(const std::string& path, long long width, long long height, long long frames);

/// The fixed palette reproduces `frame` at kLineDrawingMinPsnrDb or better.
bool is_line_drawing(const Image& frame);

/// Index of the palette entry closest to `c` (the cube's per-channel rounding, or a grey).
std::uint8_t palette_index(Rgb c);
/// The fixed palette, 256 x RGB8.
const std::array<std::array<std::uint8_t, 3>, 256>& gif_palette();

/// Frame delay in GIF units (1/100 s) for a frame rate, at least 2 (browsers clamp smaller ones).
int gif_delay_for_fps(double fps);

class GifWriter {
 public:
  /// Opens `path` for frames of width x height; throws std::runtime_error naming the file.
  GifWriter(const std::string& path, int width, int height, int delay_cs = 4, bool loop = true,
            GifColours colours = GifColours::kAuto);
  ~GifWriter();  // without close(): abandons the file (temp removed)
  GifWriter(const GifWriter&) = delete;
  GifWriter& operator=(const GifWriter&) = delete;

  /// Appends a frame; it must have the size given to the constructor.
  void add_frame(const Image& frame);
  /// Finishes the file and moves it to its final name: finish() then commit().
  void close();
  /// Finishes the encoding under the temporary name; the final name is not touched yet, so a
  /// command with several outputs can complete all of them before committing any.
  void finish();
  /// Moves the finished file to its final name.
  void commit();
  int frames() const { return frames_; }
  /// The palette in use (decided by the first frame): true = adaptive (photograph).
  bool adaptive() const { return adaptive_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int width_, height_, delay_cs_, frames_ = 0;
  bool loop_ = true, adaptive_ = false;
  GifColours colours_ = GifColours::kAuto;
};

}  // namespace suhmo::media
