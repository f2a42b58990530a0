// Anchor transformations and the anchor table (see anchors.hpp).
#include "metrics/anchors.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <stdexcept>

#include "metrics/evaluation.hpp"
#include "metrics/features.hpp"
#include "metrics/motion_stats.hpp"
#include "metrics/pca.hpp"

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
  return {name, suite.evaluate(test, windows), suite.fld_drift(test, long_seqs, o.length, o.drift_length),
          suite.implausible_drift(long_seqs, o.length, o.drift_length)};
}

// The similarity taking a frame to its aligned shape: a = R (x - c) / r.
struct Similarity {
  Eigen::Vector2d centroid;
  double radius = 1, cos_t = 1, sin_t = 0;
};

Similarity similarity_to(const FrameRef& frame, const Eigen::RowVectorXd& mean) {
  Similarity s;
  const FrameGeometry g = frame_geometry(frame);
  s.centroid = g.centroid, s.radius = g.rms_radius;
  double dot = 0, cross = 0;
  for (int i = 0; i < kNumLandmarks; ++i) {
    const double x0 = (frame(2 * i) - g.centroid.x()) / g.rms_radius, x1 = (frame(2 * i + 1) - g.centroid.y()) / g.rms_radius;
    dot += x0 * mean(2 * i) + x1 * mean(2 * i + 1);
    cross += x0 * mean(2 * i + 1) - x1 * mean(2 * i);
  }
  const double th = std::atan2(cross, dot);
  s.cos_t = std::cos(th), s.sin_t = std::sin(th);
  return s;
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

TrackMatrix slowed_anchor(const TrackMatrix& seq, double factor) {
  if (!(factor > 0)) throw std::invalid_argument("slowed_anchor: factor must be positive");
  const Eigen::Index T = seq.rows();
  const Eigen::Index n = T < 2 ? T : static_cast<Eigen::Index>(std::floor((T - 1) / factor + 1e-9)) + 1;
  TrackMatrix out(n, seq.cols());
  for (Eigen::Index t = 0; t < n; ++t) {
    const double u = std::min(static_cast<double>(t) * factor, static_cast<double>(T - 1));
    const Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(std::floor(u)), T - 1);
    const Eigen::Index j = std::min<Eigen::Index>(i + 1, T - 1);
    const double w = u - static_cast<double>(i);
    out.row(t) = (1 - w) * seq.row(i) + w * seq.row(j);
  }
  return out;
}

TrackMatrix jittered_anchor(const TrackMatrix& seq, double speed, std::mt19937_64& rng) {
  const double sigma = speed * frame_geometry(seq.row(0)).rms_radius / std::sqrt(std::numbers::pi);
  std::normal_distribution<double> noise(0.0, sigma);
  TrackMatrix out = seq;
  for (Eigen::Index t = 0; t < out.rows(); ++t)
    for (Eigen::Index c = 0; c < out.cols(); ++c) out(t, c) += noise(rng);
  return out;
}

TrackMatrix frozen_anchor(const TrackMatrix& seq, int frames) {
  TrackMatrix out = seq;
  const Eigen::Index keep = std::clamp<Eigen::Index>(frames, 1, std::max<Eigen::Index>(1, seq.rows()));
  for (Eigen::Index t = keep; t < out.rows(); ++t) out.row(t) = seq.row(keep - 1);
  return out;
}

ShapeBasis fit_shape_basis(const std::vector<TrackMatrix>& train, const PlausibilityModel& plausibility, int components) {
  std::vector<std::pair<std::size_t, Eigen::Index>> all;
  for (std::size_t k = 0; k < train.size(); ++k)
    for (Eigen::Index t = 0; t < train[k].rows(); ++t) all.emplace_back(k, t);
  const auto pick = spread_indices(all.size(), 3000);
  Eigen::MatrixXd shapes(static_cast<Eigen::Index>(pick.size()), kFrameDim);
  for (std::size_t i = 0; i < pick.size(); ++i)
    shapes.row(static_cast<Eigen::Index>(i)) = plausibility.align(train[all[pick[i]].first].row(all[pick[i]].second));
  const Pca pca = Pca::fit(shapes, {components, 0.95});
  ShapeBasis b;
  b.mean = plausibility.mean_shape();
  // The basis is recovered by projecting the identity: project(x) = (x - mean) B.
  const Eigen::MatrixXd zero_scores = pca.project(Eigen::MatrixXd::Zero(1, kFrameDim));
  const Eigen::MatrixXd unit_scores = pca.project(Eigen::MatrixXd::Identity(kFrameDim, kFrameDim));
  b.directions = (unit_scores.rowwise() - zero_scores.row(0));
  b.sd = pca.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return b;
}

TrackMatrix drifting_anchor(const TrackMatrix& seq, const ShapeBasis& basis, double reach_at_40, std::mt19937_64& rng) {
  const Eigen::Index K = basis.directions.cols();
  const double step = reach_at_40 / std::sqrt(40.0 * static_cast<double>(K));
  std::normal_distribution<double> z(0.0, 1.0);
  Eigen::VectorXd coeff = Eigen::VectorXd::Zero(K);
  TrackMatrix out = seq;
  for (Eigen::Index t = 1; t < seq.rows(); ++t) {
    for (Eigen::Index k = 0; k < K; ++k) coeff(k) += step * basis.sd(k) * z(rng);
    const Eigen::VectorXd delta = basis.directions * coeff;  // aligned (unit-radius) coordinates
    const Similarity s = similarity_to(seq.row(t), basis.mean);
    // Back into the frame: x = c + r R^T a, so dx = r R^T delta.
    for (int i = 0; i < kNumLandmarks; ++i) {
      const double a0 = delta(2 * i), a1 = delta(2 * i + 1);
      out(t, 2 * i) += s.radius * (s.cos_t * a0 + s.sin_t * a1);
      out(t, 2 * i + 1) += s.radius * (-s.sin_t * a0 + s.cos_t * a1);
    }
  }
  return out;
}

std::vector<AnchorRow> compute_anchors(const std::vector<TrackMatrix>& train, const std::vector<TrackMatrix>& test,
                                       const SuiteConfig& config, const AnchorOptions& options) {
  return compute_anchors(MetricSuite::fit(train, test, config), train, test, options);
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
  const auto slowed_tracks = transform_all(train, [](const TrackMatrix& t) { return slowed_anchor(t, 0.5); });
  const ShapeBasis basis = fit_shape_basis(train, suite.plausibility());
  const Transform to_jitter = [&](const TrackMatrix& s) { return jittered_anchor(s, speed, rng); };
  const Transform to_drift = [&](const TrackMatrix& s) { return drifting_anchor(s, basis, o.drift_reach, rng); };
  const Transform to_frozen = [](const TrackMatrix& s) { return frozen_anchor(s, 10); };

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
  rows.push_back(score(suite, "slowed", test, cut_windows(slowed_tracks, o.length, o.stride),
                       long_pieces(slowed_tracks, o.drift_length), o));
  rows.push_back(score(suite, "jittered", test, transform_all(windows, to_jitter), transform_all(long_real, to_jitter), o));
  rows.push_back(score(suite, "drifting", test, transform_all(windows, to_drift), transform_all(long_real, to_drift), o));
  rows.push_back(score(suite, "frozen", test, transform_all(windows, to_frozen), transform_all(long_real, to_frozen), o));
  return rows;
}

namespace {

// The metrics of one row, in table order, with their column names.
std::vector<std::pair<std::string, double>> row_metrics(const AnchorRow& r) {
  std::vector<std::pair<std::string, double>> m;
  m.emplace_back("FLD", r.report.fld.distance);
  for (const FmdScore& f : r.report.fmd) m.emplace_back("FMD_" + std::to_string(f.tau), f.result.distance);
  for (const KmdScore& k : r.report.kmd) m.emplace_back("KMD_" + std::to_string(k.tau), k.result.value);
  m.emplace_back("t-FMD_40", r.report.tfmd.distance);
  m.emplace_back("speed", r.report.speed_ratio);
  m.emplace_back("static", r.report.static_share);
  m.emplace_back("implaus", r.report.implausible_share);
  m.emplace_back("FLDdrift", r.drift.empty() ? std::nan("") : r.drift.back().distance);
  m.emplace_back("impl@400", r.implausible_drift.empty() ? std::nan("") : r.implausible_drift.back());
  return m;
}

std::string table(const std::vector<AnchorRow>& rows, const AnchorRow* reference) {
  if (rows.empty()) return "";
  char buf[64];
  std::string out = reference ? "anchor/real" : "anchor     ";
  for (const auto& [name, v] : row_metrics(rows.front())) {
    std::snprintf(buf, sizeof buf, " %8s", name.c_str());
    out += buf;
  }
  out += '\n';
  const auto ref = reference ? row_metrics(*reference) : std::vector<std::pair<std::string, double>>{};
  for (const AnchorRow& r : rows) {
    std::snprintf(buf, sizeof buf, "%-11s", r.name.c_str());
    out += buf;
    const auto m = row_metrics(r);
    for (std::size_t i = 0; i < m.size(); ++i) {
      const double v = reference ? (i < ref.size() && ref[i].second != 0 ? m[i].second / ref[i].second : std::nan("")) : m[i].second;
      std::snprintf(buf, sizeof buf, " %8.2f", v);
      out += buf;
    }
    out += '\n';
  }
  return out;
}

}  // namespace

std::string format_anchors(const std::vector<AnchorRow>& rows) {
  std::string out = table(rows, nullptr);
  if (!rows.empty() && !rows.front().report.kmd.empty()) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "(KMD = %g x MMD2_u; FLDdrift, impl@400: last 40-frame block of the 400-frame drift; KMD_40 N = %ld vs %ld real)\n",
                  KernelOptions{}.scale, rows.front().report.kmd.back().result.n, rows.front().report.kmd.back().result.m);
    out += buf;
  }
  return out;
}

std::string format_anchor_ratios(const std::vector<AnchorRow>& rows, const std::string& reference) {
  for (const AnchorRow& r : rows)
    if (r.name == reference) return table(rows, &r);
  return "";
}

}  // namespace suhmo::metrics
