// Reads an animated GIF back as a viewer shows it, for the tests of the GIF writer's output.
#pragma once

#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "raster/image.hpp"

#ifdef SUHMO_HAVE_GIFLIB
#include <gif_lib.h>

namespace suhmo::testing {

// Every frame of a GIF as a viewer shows it (sub-rectangles and transparency composed).
inline std::vector<media::Image> read_gif(const std::string& path) {
  int err = 0;
  GifFileType* gif = DGifOpenFileName(path.c_str(), &err);
  REQUIRE(gif != nullptr);
  REQUIRE(DGifSlurp(gif) == GIF_OK);
  std::vector<media::Image> frames;
  media::Image canvas(gif->SWidth, gif->SHeight);
  for (int i = 0; i < gif->ImageCount; ++i) {
    const SavedImage& im = gif->SavedImages[i];
    GraphicsControlBlock gcb{};
    gcb.TransparentColor = NO_TRANSPARENT_COLOR;
    DGifSavedExtensionToGCB(gif, i, &gcb);
    const ColorMapObject* map = im.ImageDesc.ColorMap ? im.ImageDesc.ColorMap : gif->SColorMap;
    for (int y = 0; y < im.ImageDesc.Height; ++y)
      for (int x = 0; x < im.ImageDesc.Width; ++x) {
        const int k = im.RasterBits[y * im.ImageDesc.Width + x];
        if (k == gcb.TransparentColor) continue;
        const GifColorType c = map->Colors[k];
        canvas.at(im.ImageDesc.Left + x, im.ImageDesc.Top + y) = {c.Red / 255.f, c.Green / 255.f, c.Blue / 255.f};
      }
    frames.push_back(canvas);
  }
  DGifCloseFile(gif, &err);
  return frames;
}

}  // namespace suhmo::testing
#endif
