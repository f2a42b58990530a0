// PNG writing (stb_image_write) and PNG/JPEG reading (stb_image) for frames, contact sheets,
// motion maps and background photos. Every error names the file. Writes are atomic (see
// io/atomic_file.hpp).
#pragma once

#include <string>

#include "raster/image.hpp"

namespace suhmo::media {

/// Writes an 8-bit RGB PNG.
void write_png(const std::string& path, const Image& img);
/// Writes channel `channel` of a planar image as an 8-bit gray PNG, values scaled by `gain`
/// then clamped to [0, 1] (motion maps have small values: use gain = 1 / max).
void write_png_gray(const std::string& path, const PlanarImage& img, int channel = 0, float gain = 1.f);
/// Reads a PNG, JPEG (or anything else stb_image decodes: BMP, TGA, ...) as RGB.
Image read_image(const std::string& path);

/// Lower-cased extension including the dot (".png"), or "" when there is none: picks an
/// output's format.
std::string lower_extension(const std::string& path);

}  // namespace suhmo::media
