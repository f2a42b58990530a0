// MetricSuite: fitting the feature spaces on real train data and evaluating sets (see suite.hpp).
#include "metrics/suite.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "metrics/evaluation.hpp"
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

std::vector<TrackMatrix> thinned(std::vector<TrackMatrix> windows, int max_count) {
  if (max_count <= 0 || windows.size() <= static_cast<std::size_t>(max_count)) return windows;
  std::vector<TrackMatrix> out;
  for (std::size_t i : spread_indices(windows.size(), static_cast<std::size_t>(max_count))) out.push_back(std::move(windows[i]));
  return out;
}

}  // namespace

MetricSuite MetricSuite::fit(const std::vector<TrackMatrix>& real_train, const SuiteConfig& config) {
  MetricSuite s;
  s.config_ = config;
  s.fld_space_ = FeatureSpace::fit(frame_features(real_train), {kFrameDim}, config.fld_components);
  for (int tau : config.fmd_taus) {
    const auto windows = cut_windows(real_train, tau, tau);
    s.fmd_.push_back({tau,
                      FeatureSpace::fit(motion_window_features(windows, tau), motion_feature_blocks(tau),
                                        config.window_components),
                      KernelMotionSpace::fit(windows, tau, config.kmd_components, config.static_fraction)});
  }
  const int len = config.tfmd_length;
  const auto map_windows = cut_windows(real_train, len, evaluation_stride(len));
  const Eigen::MatrixXd maps = motion_map_features(map_windows, config.motion_map);
  s.tfmd_space_ = FeatureSpace::fit(maps, {static_cast<int>(maps.cols())}, config.window_components);
  s.plausibility_ = PlausibilityModel::fit(real_train, config.plausibility);
  return s;
}

MetricSuite MetricSuite::fit(const std::vector<TrackMatrix>& real_train, const std::vector<TrackMatrix>& held_out,
                             const SuiteConfig& config) {
  MetricSuite s = fit(real_train, config);
  s.calibrate_plausibility(held_out);
  return s;
}

KmdScore MetricSuite::kmd(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated, int tau) const {
  for (const WindowMetric& m : fmd_) {
    if (m.tau != tau) continue;
    const int stride = std::max(1, tau / std::max(1, config_.kmd_stride_divisor));
    const auto real_w = thinned(cut_windows(real, tau, stride), config_.kmd_max_windows);
    const auto gen_w = thinned(cut_windows(generated, tau, stride), config_.kmd_max_windows);
    KmdScore k;
    k.tau = tau;
    if (real_w.size() < kMinWindows || gen_w.size() < kMinWindows) return k;
    k.result = kernel_distance(m.kernel_space.embed(real_w), m.kernel_space.embed(gen_w), config_.kernel);
    k.windows = static_cast<long>(gen_w.size());
    return k;
  }
  throw std::invalid_argument("kmd: tau " + std::to_string(tau) + " is not one of the suite's FMD scales");
}

std::vector<KmdScore> MetricSuite::kmd(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated) const {
  std::vector<KmdScore> out;
  for (const WindowMetric& m : fmd_) {
    KmdScore k = kmd(real, generated, m.tau);
    if (k.windows > 0) out.push_back(k);
  }
  return out;
}

std::vector<double> MetricSuite::implausible_drift(const std::vector<TrackMatrix>& generated, int block, int max_frames) const {
  if (!plausibility_.calibrated()) return {};
  return plausibility_.block_shares(generated, block, max_frames);
}

GaussianStats MetricSuite::fld_stats(const std::vector<TrackMatrix>& seqs) const {
  return fit_gaussian(fld_space_.embed(frame_features(seqs)));
}

FrechetResult MetricSuite::fld_against(const GaussianStats& real_frames, const std::vector<TrackMatrix>& generated) const {
  return frechet_distance(real_frames, fld_stats(generated));
}

MetricReport MetricSuite::evaluate(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated) const {
  return evaluate(real, generated, real, generated);
}

MetricReport MetricSuite::evaluate(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated,
                                   const std::vector<TrackMatrix>& kmd_real,
                                   const std::vector<TrackMatrix>& kmd_generated) const {
  MetricReport r;
  r.kmd = kmd(kmd_real, kmd_generated);
  if (plausibility_.calibrated()) {
    r.implausible_share = plausibility_.implausible_share(kmd_generated);
    for (const TrackMatrix& g : kmd_generated) r.plausibility_frames += static_cast<long>(g.rows());
  }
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
