// Motion maps via the shared rasteriser, box-summed to the feature resolution (see motion_map.hpp).
#include "metrics/motion_map.hpp"

#include <cmath>
#include <stdexcept>

#include "metrics/features.hpp"

namespace suhmo::metrics {
namespace {

// Normalised coordinates (RMS radius units, centred) to the rasteriser's [0, 1] square.
TrackMatrix to_unit_square(const TrackMatrix& normalised, double half_extent) {
  return (normalised.array() / (2.0 * half_extent) + 0.5).matrix();
}

// Sums factor x factor blocks of the single-channel `img` into one pixel each.
Eigen::MatrixXd box_sum(const media::PlanarImage& img, int factor) {
  const int out = img.height / factor;
  Eigen::MatrixXd map = Eigen::MatrixXd::Zero(out, out);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) map(y / factor, x / factor) += img.at(0, y, x);
  return map;
}

void check_options(const MotionMapOptions& o) {
  if (o.resolution < 1 || o.raster_resolution % o.resolution != 0)
    throw std::invalid_argument("motion_map: raster_resolution must be a multiple of resolution");
  if (!(o.half_extent > 0) || !(o.ema_half_life > 0))
    throw std::invalid_argument("motion_map: half_extent and ema_half_life must be positive");
}

}  // namespace

Eigen::MatrixXd motion_map(const TrackMatrix& window, const MotionMapOptions& options) {
  check_options(options);
  media::MotionMapOptions raster;
  raster.weighting = options.weighting;
  raster.ema_decay = std::exp2(-1.0 / options.ema_half_life);
  raster.regions = false;
  const TrackMatrix unit = to_unit_square(normalize_by_first_frame(window), options.half_extent);
  return box_sum(media::motion_map(unit, options.raster_resolution, raster), options.raster_resolution / options.resolution);
}

Eigen::MatrixXd motion_map_features(const std::vector<TrackMatrix>& windows, const MotionMapOptions& options) {
  const Eigen::Index d = static_cast<Eigen::Index>(options.resolution) * options.resolution;
  Eigen::MatrixXd out(static_cast<Eigen::Index>(windows.size()), d);
  for (std::size_t i = 0; i < windows.size(); ++i) {
    const Eigen::MatrixXd map = motion_map(windows[i], options);
    out.row(static_cast<Eigen::Index>(i)) = Eigen::Map<const Eigen::RowVectorXd>(map.data(), d);
  }
  return out;
}

}  // namespace suhmo::metrics
