// Motion maps for t-FMD_40, the landmark-space analogue of the paper's t-FID (§4.2): a window of
// frames is rasterised and summed into one gray image, weighted towards the last frame, so that
// pixel intensity encodes time and a static sequence gives a sharp map, a moving one a smeared map.
//
// Rasterisation is the shared rasteriser (raster/raster.hpp), media::motion_map (binary single-pixel dots as in
// the reference `fast_seq2img`, one gray channel here). Dots are drawn at `raster_resolution` and
// the map is then box-summed down to `resolution`, which makes it vary almost continuously with
// sub-pixel motion instead of jumping whole pixels, and keeps the feature small (32² = 1024).
//
// Weighting: the paper describes an exponential moving average centred on the last frame; the
// authors' code uses a linear ramp linspace(0.2, 0.8) instead (spec §7, §9.5). Both are offered.
// The paper gives no EMA decay; our default half-life of 20 frames gives the first of 40 frames
// 0.25x the weight of the last, the same contrast as the code's ramp (0.2 / 0.8). (media's own
// default, a half-life of 8 frames, would leave the first half of a 40-frame window nearly invisible.)
//
// Geometry: each window is normalised with one similarity, the first frame's (centroid to the image
// centre, RMS radius to resolution / (2 half_extent) pixels), so translation and scale change inside
// the window stay visible. Points beyond the edge are clamped onto it by the rasteriser.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "data/landmarks.hpp"
#include "raster/raster.hpp"

namespace suhmo::metrics {

struct MotionMapOptions {
  int resolution = 32;          // the feature map is resolution x resolution
  int raster_resolution = 128;  // dots are drawn at this size, a multiple of `resolution`
  double half_extent = 3.0;     // normalised units (RMS radii) from the centre to the image edge
  media::MotionWeighting weighting = media::MotionWeighting::kEma;
  double ema_half_life = 20.0;  // frames, kEma only
};

/// The motion map of one window (any length >= 1): resolution x resolution, row = y, summing to 68.
Eigen::MatrixXd motion_map(const TrackMatrix& window, const MotionMapOptions& options);

/// t-FMD raw features: one flattened motion map per window, N x resolution².
Eigen::MatrixXd motion_map_features(const std::vector<TrackMatrix>& windows, const MotionMapOptions& options);

}  // namespace suhmo::metrics
