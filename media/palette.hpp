// Colour quantisation for GIFs of photographs: an adaptive palette (median cut over a 5-bit-per-
// channel histogram), Floyd-Steinberg error diffusion onto it, and the test that decides whether
// a picture is a line drawing (kept on the fixed palette of media/gif.hpp) or a photograph.
//
// Why median cut and error diffusion: a warped photo has thousands of skin and background tones
// and smooth gradients; 255 colours chosen from the photo's own histogram plus diffusion of the
// rounding error reproduce the photo fixture at 37.2 dB PSNR, the fixed 6x7x6 cube at 25.3 dB
// (docs/media.md). Ordered dithering would be steadier between frames but
// noisier; the frames of a photo animation share the background pixels exactly, and error
// diffusion is deterministic, so the still parts do not shimmer.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "raster/image.hpp"

namespace suhmo::media {

using Rgb8 = std::array<std::uint8_t, 3>;

/// Up to `colours` entries (1..256) fitted to `image` by median cut: the box of the colour
/// histogram with the largest count x extent is split at its weighted median along its longest
/// side until there are `colours` boxes; each entry is its box's mean. `reserved` colours (e.g.
/// the frame counter's white and dark grey) come first and count towards `colours`.
std::vector<Rgb8> median_cut_palette(const Image& image, int colours, std::span<const Rgb> reserved = {});

/// Nearest-colour lookup into a fixed palette, cached per 6-bit-per-channel colour cell.
class PaletteMap {
 public:
  explicit PaletteMap(std::vector<Rgb8> palette);
  const std::vector<Rgb8>& palette() const { return palette_; }
  /// Index of the entry nearest to `c` (squared RGB distance, of the cell centre of `c`).
  std::uint8_t nearest(Rgb c);

 private:
  std::vector<Rgb8> palette_;
  std::vector<std::int16_t> cache_;  // 64^3 cells, -1 = not yet computed
};

/// Palette indices of `image` (row-major) with Floyd-Steinberg error diffusion (serpentine scan).
/// With `previous` (the indices shown before, same size), a pixel keeps its previous index when
/// that colour is within `keep_tolerance` (Euclidean RGB distance, [0, 1] units) of the wanted
/// one, the error of the choice being diffused as usual: a still or barely changing region then
/// does not re-dither from frame to frame (no shimmer, and a GIF stores it as unchanged).
void floyd_steinberg(const Image& image, PaletteMap& map, std::vector<std::uint8_t>& indices,
                     const std::vector<std::uint8_t>* previous = nullptr, float keep_tolerance = 0);

/// Peak signal-to-noise ratio in dB of `b` against `a` over all three channels (values in
/// [0, 1]); +inf for identical images. Sizes must match.
double psnr_db(const Image& a, const Image& b);

}  // namespace suhmo::media
