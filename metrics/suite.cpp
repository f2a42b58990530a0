// MetricSuite: fitting the feature spaces on real train data and evaluating sets (see suite.hpp).
#include "metrics/suite.hpp"

#include <algorithm>
#include <stdexcept>

#include "metrics/motion_stats.hpp"

namespace suhmo::metrics {
namespace {

constexpr int kMinWindows = 2;  // a covariance needs at least two samples

// Fréchet distance between two sets of raw features embedded in `space`.
FrechetResult embedded_distance(const FeatureSpace& space, const Eigen::MatrixXd& real_raw,
                                const Eigen::MatrixXd& generated_raw) {
  return frechet_distance(fit_gaussian(space.embed(real_raw)), fit_gaussian(space.embed(generated_raw)));
}

int evaluation_stride(int tau) { return std::max(1, tau / 2); }

}  // namespace

MetricSuite MetricSuite::fit(const std::vector<TrackMatrix>& real_train, const SuiteConfig& config) {
  MetricSuite s;
  s.config_ = config;
  s.fld_space_ = FeatureSpace::fit(frame_features(real_train), {kFrameDim}, config.fld_components);
  for (int tau : config.fmd_taus) {
    const auto windows = cut_windows(real_train, tau, tau);
    s.fmd_.push_back({tau, FeatureSpace::fit(motion_window_features(windows, tau), motion_feature_blocks(tau),
                                             config.window_components)});
  }
  const int len = config.tfmd_length;
  const auto map_windows = cut_windows(real_train, len, evaluation_stride(len));
  const Eigen::MatrixXd maps = motion_map_features(map_windows, config.motion_map);
  s.tfmd_space_ = FeatureSpace::fit(maps, {static_cast<int>(maps.cols())}, config.window_components);
  return s;
}

GaussianStats MetricSuite::fld_stats(const std::vector<TrackMatrix>& seqs) const {
  return fit_gaussian(fld_space_.embed(frame_features(seqs)));
}

FrechetResult MetricSuite::fld_against(const GaussianStats& real_frames, const std::vector<TrackMatrix>& generated) const {
  return frechet_distance(real_frames, fld_stats(generated));
}

MetricReport MetricSuite::evaluate(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated) const {
  MetricReport r;
  r.fld = fld_against(fld_stats(real), generated);
  for (const WindowMetric& m : fmd_) {
    const int stride = evaluation_stride(m.tau);
    const auto real_w = cut_windows(real, m.tau, stride);
    const auto gen_w = cut_windows(generated, m.tau, stride);
    if (real_w.size() < kMinWindows || gen_w.size() < kMinWindows) continue;
    r.fmd.push_back({m.tau,
                     embedded_distance(m.space, motion_window_features(real_w, m.tau), motion_window_features(gen_w, m.tau)),
                     static_cast<long>(gen_w.size())});
  }
  const int len = config_.tfmd_length;
  const auto real_maps = cut_windows(real, len, evaluation_stride(len));
  const auto gen_maps = cut_windows(generated, len, evaluation_stride(len));
  if (real_maps.size() >= kMinWindows && gen_maps.size() >= kMinWindows) {
    r.tfmd = embedded_distance(tfmd_space_, motion_map_features(real_maps, config_.motion_map),
                               motion_map_features(gen_maps, config_.motion_map));
    r.tfmd_windows = static_cast<long>(gen_maps.size());
  }
  const double real_speed = mean_speed(real);
  r.speed_ratio = real_speed > 0 ? mean_speed(generated) / real_speed : 0.0;
  r.static_threshold = static_threshold(real, config_.static_fraction);
  r.static_share = static_share(generated, r.static_threshold);
  r.real_static_share = static_share(real, r.static_threshold);
  return r;
}

std::vector<FrechetResult> MetricSuite::fld_drift(const std::vector<TrackMatrix>& real,
                                                  const std::vector<TrackMatrix>& generated, int block,
                                                  int max_frames) const {
  if (block < 1) throw std::invalid_argument("fld_drift: block must be positive");
  const GaussianStats real_frames = fld_stats(real);
  std::vector<FrechetResult> curve;
  for (int start = 0; start + block <= max_frames; start += block) {
    std::vector<TrackMatrix> blocks;
    for (const TrackMatrix& g : generated)
      if (g.rows() >= start + block) blocks.emplace_back(g.middleRows(start, block));
    if (blocks.empty()) break;
    // FLD needs more frames than its 32 components: pass several sequences, not one.
    curve.push_back(fld_against(real_frames, blocks));
  }
  return curve;
}

}  // namespace suhmo::metrics
