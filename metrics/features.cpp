// Landmark normalisation, window cutting and the FLD / FMD raw features (see features.hpp).
#include "metrics/features.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>
#include <utility>
#include <numeric>
#include <stdexcept>

namespace suhmo::metrics {
namespace {

// The 68 points of a frame as a 68 x 2 view (x, y per row) of the interleaved 136-wide row.
using PointsMap = Eigen::Map<const Eigen::Matrix<double, kNumLandmarks, 2, Eigen::RowMajor>>;

PointsMap points_of(const FrameRef& frame) { return PointsMap(frame.data()); }

void check_width(const TrackMatrix& seq) {
  if (seq.cols() != kFrameDim) throw std::invalid_argument("metrics: a track must have 136 columns");
}

// Applies (p - centroid) / scale to every point of `row`.
void apply_similarity(Eigen::Ref<Eigen::RowVectorXd> row, const FrameGeometry& g) {
  for (int p = 0; p < kNumLandmarks; ++p) {
    row(2 * p) = (row(2 * p) - g.centroid.x()) / g.rms_radius;
    row(2 * p + 1) = (row(2 * p + 1) - g.centroid.y()) / g.rms_radius;
  }
}

}  // namespace

FrameGeometry frame_geometry(const FrameRef& frame) {
  const PointsMap pts = points_of(frame);
  FrameGeometry g;
  g.centroid = pts.colwise().mean().transpose();
  g.rms_radius = std::sqrt((pts.rowwise() - g.centroid.transpose()).rowwise().squaredNorm().mean());
  if (!(g.rms_radius > 0)) throw std::invalid_argument("metrics: degenerate frame (all points equal)");
  return g;
}

TrackMatrix normalize_frames(const TrackMatrix& seq) {
  check_width(seq);
  TrackMatrix out = seq;
  for (Eigen::Index t = 0; t < out.rows(); ++t) apply_similarity(out.row(t), frame_geometry(seq.row(t)));
  return out;
}

TrackMatrix normalize_by_first_frame(const TrackMatrix& seq) {
  check_width(seq);
  TrackMatrix out = seq;
  if (seq.rows() == 0) return out;
  const FrameGeometry g = frame_geometry(seq.row(0));
  for (Eigen::Index t = 0; t < out.rows(); ++t) apply_similarity(out.row(t), g);
  return out;
}

std::vector<WindowOrigin> window_origins(const std::vector<TrackMatrix>& seqs, int length, int stride) {
  if (length < 1 || stride < 1) throw std::invalid_argument("window length and stride must be positive");
  std::vector<WindowOrigin> origins;
  for (std::size_t i = 0; i < seqs.size(); ++i)
    for (Eigen::Index start = 0; start + length <= seqs[i].rows(); start += stride) origins.push_back({i, start});
  return origins;
}

std::vector<TrackMatrix> cut_windows(const std::vector<TrackMatrix>& seqs, int length, int stride) {
  std::vector<TrackMatrix> windows;
  for (const WindowOrigin& o : window_origins(seqs, length, stride)) windows.emplace_back(seqs[o.sequence].middleRows(o.start, length));
  return windows;
}

Eigen::MatrixXd frame_features(const std::vector<TrackMatrix>& seqs) {
  const Eigen::Index total = std::accumulate(seqs.begin(), seqs.end(), Eigen::Index{0},
                                             [](Eigen::Index n, const TrackMatrix& s) { return n + s.rows(); });
  Eigen::MatrixXd out(total, kFrameDim);
  Eigen::Index row = 0;
  for (const TrackMatrix& s : seqs) {
    out.middleRows(row, s.rows()) = normalize_frames(s);
    row += s.rows();
  }
  return out;
}

Eigen::MatrixXd motion_window_features(const std::vector<TrackMatrix>& windows, int tau) {
  if (tau < 2) throw std::invalid_argument("motion_window_features: tau must be >= 2");
  const Eigen::Index half = static_cast<Eigen::Index>(tau - 1) * kFrameDim;
  Eigen::MatrixXd out(static_cast<Eigen::Index>(windows.size()), 2 * half);
  for (std::size_t i = 0; i < windows.size(); ++i) {
    if (windows[i].rows() != tau) throw std::invalid_argument("motion_window_features: window length != tau");
    const TrackMatrix w = normalize_by_first_frame(windows[i]);
    const TrackMatrix velocity = w.bottomRows(tau - 1) - w.topRows(tau - 1);
    const TrackMatrix displacement = w.bottomRows(tau - 1).rowwise() - w.row(0);
    // Row-major storage makes each matrix's data its frames flattened in time order.
    const auto row = static_cast<Eigen::Index>(i);
    out.row(row).head(half) = Eigen::Map<const Eigen::RowVectorXd>(velocity.data(), half);
    out.row(row).tail(half) = Eigen::Map<const Eigen::RowVectorXd>(displacement.data(), half);
  }
  return out;
}

Eigen::MatrixXd velocity_window_features(const std::vector<TrackMatrix>& windows, int tau) {
  if (tau < 2) throw std::invalid_argument("velocity_window_features: tau must be >= 2");
  const Eigen::Index width = static_cast<Eigen::Index>(tau - 1) * kFrameDim;
  Eigen::MatrixXd out(static_cast<Eigen::Index>(windows.size()), width);
  for (std::size_t i = 0; i < windows.size(); ++i) {
    if (windows[i].rows() != tau) throw std::invalid_argument("velocity_window_features: window length != tau");
    const TrackMatrix w = normalize_by_first_frame(windows[i]);
    const TrackMatrix velocity = w.bottomRows(tau - 1) - w.topRows(tau - 1);
    out.row(static_cast<Eigen::Index>(i)) = Eigen::Map<const Eigen::RowVectorXd>(velocity.data(), width);
  }
  return out;
}

Eigen::MatrixXd motion_energy_features(const std::vector<TrackMatrix>& windows, int tau) {
  if (tau < 3) throw std::invalid_argument("motion_energy_features: tau must be >= 3");
  Eigen::MatrixXd out(static_cast<Eigen::Index>(windows.size()), 2);
  for (std::size_t i = 0; i < windows.size(); ++i) {
    if (windows[i].rows() != tau) throw std::invalid_argument("motion_energy_features: window length != tau");
    const TrackMatrix w = normalize_by_first_frame(windows[i]);
    const TrackMatrix velocity = w.bottomRows(tau - 1) - w.topRows(tau - 1);
    const TrackMatrix acceleration = velocity.bottomRows(tau - 2) - velocity.topRows(tau - 2);
    // Squared norms summed over coordinates, averaged over (frames x points): per-point RMS.
    const auto row = static_cast<Eigen::Index>(i);
    out(row, 0) = std::sqrt(velocity.squaredNorm() / static_cast<double>((tau - 1) * kNumLandmarks));
    out(row, 1) = std::sqrt(acceleration.squaredNorm() / static_cast<double>((tau - 2) * kNumLandmarks));
  }
  return out;
}

namespace {

double median_of(Eigen::VectorXd v) {
  std::sort(v.data(), v.data() + v.size());
  const Eigen::Index n = v.size();
  return n % 2 ? v(n / 2) : 0.5 * (v(n / 2 - 1) + v(n / 2));
}

// Column means and (n - 1) standard deviations, the latter kept away from zero.
std::pair<Eigen::RowVectorXd, Eigen::RowVectorXd> column_moments(const Eigen::MatrixXd& x) {
  const Eigen::RowVectorXd mean = x.colwise().mean();
  const Eigen::RowVectorXd sd =
      ((x.rowwise() - mean).colwise().squaredNorm() / static_cast<double>(std::max<Eigen::Index>(1, x.rows() - 1)))
          .cwiseSqrt()
          .cwiseMax(1e-12);
  return {mean, sd};
}

}  // namespace

Eigen::MatrixXd KernelMotionSpace::form(const std::vector<TrackMatrix>& windows, const Eigen::MatrixXd& energy) const {
  Eigen::MatrixXd velocity = velocity_window_features(windows, tau_);
  for (Eigen::Index i = 0; i < velocity.rows(); ++i) {
    if (energy(i, 0) < energy_floor_(0)) velocity.row(i).setZero();  // still: no form
    else velocity.row(i) /= energy(i, 0);
  }
  return velocity;
}

Eigen::MatrixXd KernelMotionSpace::log_energy(const Eigen::MatrixXd& energy) const {
  Eigen::MatrixXd out(energy.rows(), energy.cols());
  for (Eigen::Index c = 0; c < energy.cols(); ++c) out.col(c) = energy.col(c).array().max(energy_floor_(c)).log().matrix();
  return out;
}

KernelMotionSpace KernelMotionSpace::fit(const std::vector<TrackMatrix>& train_windows, int tau, int components,
                                         double still_fraction) {
  if (train_windows.size() < 2) throw std::invalid_argument("KernelMotionSpace::fit: needs at least 2 train windows");
  KernelMotionSpace s;
  s.tau_ = tau;
  const Eigen::MatrixXd energy = motion_energy_features(train_windows, tau);
  s.energy_floor_.resize(2);
  for (int c = 0; c < 2; ++c) s.energy_floor_(c) = std::max(1e-12, still_fraction * median_of(energy.col(c)));
  s.form_pca_ = Pca::fit(s.form(train_windows, energy), {components, 0});
  s.form_sd_ = s.form_pca_.eigenvalues().cwiseMax(1e-24).cwiseSqrt().transpose();
  std::tie(s.log_energy_mean_, s.log_energy_sd_) = column_moments(s.log_energy(energy));
  return s;
}

Eigen::MatrixXd KernelMotionSpace::embed(const std::vector<TrackMatrix>& windows) const {
  const Eigen::MatrixXd energy = motion_energy_features(windows, tau_);
  const Eigen::Index k = form_pca_.components();
  Eigen::MatrixXd out(static_cast<Eigen::Index>(windows.size()), k + 2);
  out.leftCols(k) = form_pca_.project(form(windows, energy)).array().rowwise() / form_sd_.array();
  out.rightCols(2) = (log_energy(energy).rowwise() - log_energy_mean_).array().rowwise() / log_energy_sd_.array();
  return out;
}

std::vector<int> motion_feature_blocks(int tau) { return {(tau - 1) * kFrameDim, (tau - 1) * kFrameDim}; }

FeatureSpace FeatureSpace::fit(const Eigen::MatrixXd& train_raw, const std::vector<int>& block_sizes,
                               int components) {
  if (std::accumulate(block_sizes.begin(), block_sizes.end(), 0) != train_raw.cols())
    throw std::invalid_argument("FeatureSpace::fit: block sizes do not add up to the feature width");
  FeatureSpace fs;
  fs.column_weights_.resize(train_raw.cols());
  const Eigen::RowVectorXd mean = train_raw.colwise().mean();
  const double n1 = static_cast<double>(train_raw.rows() - 1);
  Eigen::Index start = 0;
  for (int size : block_sizes) {
    const double block_variance = (train_raw.middleCols(start, size).rowwise() - mean.segment(start, size)).squaredNorm() / n1;
    fs.column_weights_.segment(start, size).setConstant(block_variance > 0 ? 1.0 / std::sqrt(block_variance) : 1.0);
    start += size;
  }
  fs.pca_ = Pca::fit(train_raw.array().rowwise() * fs.column_weights_.array(), {components, 0});
  fs.unit_ = std::sqrt(fs.pca_.eigenvalues().mean());
  return fs;
}

Eigen::MatrixXd FeatureSpace::embed(const Eigen::MatrixXd& raw) const {
  return pca_.project(raw.array().rowwise() * column_weights_.array()) / unit_;
}

}  // namespace suhmo::metrics
