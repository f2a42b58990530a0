// Anchor transformations and the anchor table (see anchors.hpp).
#include "metrics/anchors.hpp"

#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>

#include "metrics/features.hpp"
#include "metrics/motion_stats.hpp"

namespace suhmo::metrics {
namespace {

using Transform = std::function<TrackMatrix(const TrackMatrix&)>;

std::vector<TrackMatrix> transform_all(const std::vector<TrackMatrix>& seqs, const Transform& f) {
  std::vector<TrackMatrix> out;
  out.reserve(seqs.size());
  for (const TrackMatrix& s : seqs) out.push_back(f(s));
  return out;
}

// Tracks of at least `length` frames, cut into non-overlapping pieces of exactly `length`.
std::vector<TrackMatrix> long_pieces(const std::vector<TrackMatrix>& tracks, int length) {
  return cut_windows(tracks, length, length);
}

AnchorRow score(const MetricSuite& suite, const std::string& name, const std::vector<TrackMatrix>& test,
                const std::vector<TrackMatrix>& windows, const std::vector<TrackMatrix>& long_seqs,
                const AnchorOptions& o) {
  return {name, suite.evaluate(test, windows), suite.fld_drift(test, long_seqs, o.length, o.drift_length)};
}

}  // namespace

TrackMatrix static_anchor(const TrackMatrix& seq, int length) { return seq.row(0).replicate(length, 1); }

TrackMatrix reversed_anchor(const TrackMatrix& seq) { return seq.colwise().reverse(); }

TrackMatrix doubled_speed_anchor(const TrackMatrix& seq) {
  TrackMatrix out((seq.rows() + 1) / 2, seq.cols());
  for (Eigen::Index t = 0; t < out.rows(); ++t) out.row(t) = seq.row(2 * t);
  return out;
}

TrackMatrix noise_anchor(const TrackMatrix& seq, int length, double speed, std::mt19937_64& rng) {
  // An isotropic 2-D Gaussian step with per-axis sigma has expected length sigma sqrt(pi / 2).
  const double sigma = speed * frame_geometry(seq.row(0)).rms_radius / std::sqrt(std::numbers::pi / 2);
  std::normal_distribution<double> step(0.0, sigma);
  TrackMatrix out(length, seq.cols());
  out.row(0) = seq.row(0);
  for (int t = 1; t < length; ++t)
    for (Eigen::Index c = 0; c < out.cols(); ++c) out(t, c) = out(t - 1, c) + step(rng);
  return out;
}

std::vector<AnchorRow> compute_anchors(const std::vector<TrackMatrix>& train, const std::vector<TrackMatrix>& test,
                                       const SuiteConfig& config, const AnchorOptions& options) {
  return compute_anchors(MetricSuite::fit(train, config), train, test, options);
}

std::vector<AnchorRow> compute_anchors(const MetricSuite& suite, const std::vector<TrackMatrix>& train,
                                       const std::vector<TrackMatrix>& test, const AnchorOptions& o) {
  const auto windows = cut_windows(train, o.length, o.stride);
  const auto long_real = long_pieces(train, o.drift_length);
  const double speed = mean_speed(train);
  std::mt19937_64 rng(o.seed);
  const Transform to_static_short = [&](const TrackMatrix& s) { return static_anchor(s, o.length); };
  const Transform to_static_long = [&](const TrackMatrix& s) { return static_anchor(s, o.drift_length); };
  const Transform to_noise_short = [&](const TrackMatrix& s) { return noise_anchor(s, o.length, speed, rng); };
  const Transform to_noise_long = [&](const TrackMatrix& s) { return noise_anchor(s, o.drift_length, speed, rng); };
  const auto doubled_tracks = transform_all(train, doubled_speed_anchor);

  std::vector<AnchorRow> rows;
  rows.push_back(score(suite, "real", test, windows, long_real, o));
  rows.push_back(score(suite, "static", test, transform_all(windows, to_static_short),
                       transform_all(long_real, to_static_long), o));
  rows.push_back(score(suite, "noise", test, transform_all(windows, to_noise_short),
                       transform_all(long_real, to_noise_long), o));
  rows.push_back(score(suite, "reversed", test, transform_all(windows, reversed_anchor),
                       transform_all(long_real, reversed_anchor), o));
  rows.push_back(score(suite, "doubled", test, cut_windows(doubled_tracks, o.length, o.stride),
                       long_pieces(doubled_tracks, o.drift_length), o));
  return rows;
}

std::string format_anchors(const std::vector<AnchorRow>& rows) {
  char buf[128];
  std::string out = "anchor        FLD";
  if (!rows.empty())
    for (const FmdScore& f : rows.front().report.fmd) {
      std::snprintf(buf, sizeof buf, "  %7s", ("FMD_" + std::to_string(f.tau)).c_str());
      out += buf;
    }
  out += "  t-FMD_40  speed  static  FLD drift (first..last block)\n";
  for (const AnchorRow& r : rows) {
    std::snprintf(buf, sizeof buf, "%-9s %7.2f", r.name.c_str(), r.report.fld.distance);
    out += buf;
    for (const FmdScore& f : r.report.fmd) {
      std::snprintf(buf, sizeof buf, "  %7.2f", f.result.distance);
      out += buf;
    }
    std::snprintf(buf, sizeof buf, "  %8.2f  %5.2f  %6.2f", r.report.tfmd.distance, r.report.speed_ratio,
                  r.report.static_share);
    out += buf;
    if (!r.drift.empty()) {
      std::snprintf(buf, sizeof buf, "  %.2f..%.2f", r.drift.front().distance, r.drift.back().distance);
      out += buf;
    }
    out += '\n';
  }
  return out;
}

}  // namespace suhmo::metrics
