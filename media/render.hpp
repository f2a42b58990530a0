// Composition of landmark sequences into pictures: animation frames (samples side by side,
// frame counter), contact sheets (samples as rows, every k-th frame as columns) and motion-map
// panels. Used by `suhmo render`; kept out of the command so it can be tested directly.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "data/landmarks.hpp"
#include "data/npy.hpp"
#include "raster/image.hpp"
#include "raster/raster.hpp"

namespace suhmo::media {

/// Interprets an array of shape [T, 68, 2], [T, 136], [S, T, 68, 2] or [68, 2] as S samples of
/// T x 136 frames. Throws std::runtime_error naming `name` for any other shape, an empty time
/// axis, or a non-finite value (reported with its sample and frame).
std::vector<TrackMatrix> samples_from_array(const data::NpyArray& array, const std::string& name);

struct RenderOptions {
  int panel_width = 256, panel_height = 256;  // one sample's panel
  Rgb background = kWhite;
  FaceStyle style{};
  std::optional<Image> photo;  // background photo, already resized to the panel size
  double photo_scale = 1.0;    // panel pixels per photo pixel (landmarks are photo pixels)
  bool frame_counter = true;
};

class Renderer {
 public:
  /// `samples`: all of the same length T >= 1. Without a photo, one viewport is fitted over all
  /// samples and frames so relative motion and scale stay comparable between panels.
  Renderer(std::vector<TrackMatrix> samples, RenderOptions options);

  int samples() const { return static_cast<int>(samples_.size()); }
  int frames() const { return static_cast<int>(samples_.front().rows()); }
  const Viewport& viewport() const { return viewport_; }

  /// One sample's panel at frame t.
  Image panel(int sample, int t) const;
  /// All samples side by side at frame t, with a "t/T" counter (1-based) in the corner.
  Image frame(int t) const;
  /// Samples as rows, frames 0, k, 2k, ... as columns (k chosen for at most `max_columns`),
  /// each cell labelled with its frame number.
  Image contact_sheet(int max_columns = 10) const;
  /// Per sample, the Figure-3-style motion map (black background, brighter = more recent).
  Image motion_map_panel(int sample, const MotionMapOptions& opt) const;
  /// All motion-map panels side by side.
  Image motion_maps(const MotionMapOptions& opt) const;

 private:
  std::vector<TrackMatrix> samples_;
  RenderOptions opt_;
  Viewport viewport_;
};

/// The column stride used by contact_sheet for T frames.
int contact_sheet_stride(int frames, int max_columns);

}  // namespace suhmo::media
