// Face plausibility (see plausibility.hpp).
#include "metrics/plausibility.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "data/preprocess.hpp"
#include "metrics/evaluation.hpp"

namespace suhmo::metrics {
namespace {

// Centred on the centroid and scaled to unit RMS radius; zeros for a degenerate frame.
Eigen::RowVectorXd normalized(const Eigen::Ref<const Eigen::RowVectorXd>& frame) {
  Eigen::RowVectorXd s = frame;
  double cx = 0, cy = 0;
  for (int i = 0; i < kNumLandmarks; ++i) cx += s(2 * i), cy += s(2 * i + 1);
  cx /= kNumLandmarks, cy /= kNumLandmarks;
  double ss = 0;
  for (int i = 0; i < kNumLandmarks; ++i) {
    s(2 * i) -= cx, s(2 * i + 1) -= cy;
    ss += s(2 * i) * s(2 * i) + s(2 * i + 1) * s(2 * i + 1);
  }
  const double r = std::sqrt(ss / kNumLandmarks);
  if (!(r > 1e-12) || !std::isfinite(r)) return Eigen::RowVectorXd::Zero(frame.size());
  return s / r;
}

// Rotates the centred shape x onto y (both centred): the angle maximising sum y . R x.
Eigen::RowVectorXd rotate_onto(const Eigen::RowVectorXd& x, const Eigen::RowVectorXd& y) {
  double dot = 0, cross = 0;
  for (int i = 0; i < kNumLandmarks; ++i) {
    const double x0 = x(2 * i), x1 = x(2 * i + 1), y0 = y(2 * i), y1 = y(2 * i + 1);
    dot += x0 * y0 + x1 * y1;
    cross += x0 * y1 - x1 * y0;
  }
  const double th = std::atan2(cross, dot), c = std::cos(th), s = std::sin(th);
  Eigen::RowVectorXd out(x.size());
  for (int i = 0; i < kNumLandmarks; ++i) {
    const double x0 = x(2 * i), x1 = x(2 * i + 1);
    out(2 * i) = c * x0 - s * x1;
    out(2 * i + 1) = s * x0 + c * x1;
  }
  return out;
}

Eigen::RowVectorXd unit_rms(Eigen::RowVectorXd s) {
  const double r = std::sqrt(s.squaredNorm() / kNumLandmarks);
  return r > 1e-12 ? Eigen::RowVectorXd(s / r) : s;
}

}  // namespace

Eigen::RowVectorXd align_shape(const Eigen::Ref<const Eigen::RowVectorXd>& frame, const Eigen::RowVectorXd& target) {
  return rotate_onto(normalized(frame), target);
}

Eigen::RowVectorXd mirror_shape(const Eigen::Ref<const Eigen::RowVectorXd>& frame) {
  const auto& perm = data::mirror_permutation();
  Eigen::RowVectorXd out(frame.size());
  for (int i = 0; i < kNumLandmarks; ++i) {
    out(2 * i) = -frame(2 * perm[i]);
    out(2 * i + 1) = frame(2 * perm[i] + 1);
  }
  return out;
}

PlausibilityModel PlausibilityModel::fit(const std::vector<TrackMatrix>& train, const PlausibilityOptions& options) {
  if (options.bank_frames < 1) throw std::invalid_argument("plausibility: bank_frames must be positive");
  if (!(options.quantile > 0 && options.quantile < 1)) throw std::invalid_argument("plausibility: quantile must be in (0, 1)");
  std::vector<std::pair<std::size_t, Eigen::Index>> all;  // (track, frame) of every train frame
  for (std::size_t k = 0; k < train.size(); ++k)
    for (Eigen::Index t = 0; t < train[k].rows(); ++t) all.emplace_back(k, t);
  if (all.empty()) throw std::invalid_argument("plausibility: no train frames");

  // An even spread over all frames (not a random draw) keeps the bank, and so every score,
  // deterministic and independent of any seed.
  const auto pick = spread_indices(all.size(), static_cast<std::size_t>(options.bank_frames));
  std::vector<Eigen::RowVectorXd> shapes;
  for (std::size_t i : pick) {
    Eigen::RowVectorXd s = normalized(train[all[i].first].row(all[i].second));
    if (s.squaredNorm() == 0) continue;
    shapes.push_back(s);
    if (options.mirrored) shapes.push_back(mirror_shape(s));
  }
  if (shapes.empty()) throw std::invalid_argument("plausibility: every train frame is degenerate");

  PlausibilityModel m;
  m.options_ = options;
  // Generalised Procrustes: align all to the current mean, re-average, renormalise. Starting from
  // the first shape; the mean's own rotation is pinned to that start by aligning it onto it.
  Eigen::RowVectorXd mean = shapes.front();
  for (int round = 0; round < std::max(1, options.procrustes_rounds); ++round) {
    Eigen::RowVectorXd sum = Eigen::RowVectorXd::Zero(kFrameDim);
    for (const Eigen::RowVectorXd& s : shapes) sum += rotate_onto(s, mean);
    Eigen::RowVectorXd next = rotate_onto(unit_rms(sum), shapes.front());
    const double change = (next - mean).norm();
    mean = next;
    if (change < 1e-10) break;
  }
  m.mean_ = mean;
  m.bank_.resize(static_cast<Eigen::Index>(shapes.size()), kFrameDim);
  for (std::size_t i = 0; i < shapes.size(); ++i) m.bank_.row(static_cast<Eigen::Index>(i)) = rotate_onto(shapes[i], mean);
  m.bank_norms_ = m.bank_.rowwise().squaredNorm();
  m.threshold_ = std::numeric_limits<double>::infinity();
  return m;
}

Eigen::VectorXd PlausibilityModel::distances(const std::vector<TrackMatrix>& seqs) const {
  if (bank_.rows() == 0) throw std::logic_error("plausibility: model not fitted");
  Eigen::Index n = 0;
  for (const TrackMatrix& s : seqs) n += s.rows();
  Eigen::MatrixXd q(n, kFrameDim);
  Eigen::Index row = 0;
  for (const TrackMatrix& s : seqs)
    for (Eigen::Index t = 0; t < s.rows(); ++t) q.row(row++) = align_shape(s.row(t), mean_);
  Eigen::VectorXd out(n);
  // Blocks of queries keep the cross-product matrix small (block x bank).
  constexpr Eigen::Index kBlock = 512;
  for (Eigen::Index b0 = 0; b0 < n; b0 += kBlock) {
    const Eigen::Index nb = std::min(kBlock, n - b0);
    // bank x block, so each query's scan over the bank runs down one contiguous column.
    const Eigen::MatrixXd cross = bank_ * q.middleRows(b0, nb).transpose();
    for (Eigen::Index i = 0; i < nb; ++i) {
      const double qn = q.row(b0 + i).squaredNorm();
      const double best = (bank_norms_.array() - 2 * cross.col(i).array()).minCoeff();
      out(b0 + i) = std::sqrt(std::max(0.0, qn + best));
    }
  }
  return out;
}

Eigen::VectorXd PlausibilityModel::distances(const TrackMatrix& seq) const { return distances(std::vector<TrackMatrix>{seq}); }

void PlausibilityModel::calibrate(const std::vector<TrackMatrix>& held_out) {
  Eigen::VectorXd d = distances(held_out);
  if (d.size() == 0) throw std::invalid_argument("plausibility: no held-out frames to calibrate on");
  std::vector<double> v(d.data(), d.data() + d.size());
  std::sort(v.begin(), v.end());
  // Linear interpolation between order statistics (numpy's default percentile).
  const double pos = options_.quantile * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  threshold_ = v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

bool PlausibilityModel::calibrated() const { return std::isfinite(threshold_); }

double PlausibilityModel::implausible_share(const std::vector<TrackMatrix>& seqs) const {
  const Eigen::VectorXd d = distances(seqs);
  if (d.size() == 0) return std::nan("");
  return static_cast<double>((d.array() > threshold_).count()) / static_cast<double>(d.size());
}

std::vector<double> PlausibilityModel::block_shares(const std::vector<TrackMatrix>& seqs, int block, int max_frames) const {
  if (block < 1) throw std::invalid_argument("plausibility: block must be positive");
  std::vector<double> out;
  for (int start = 0; start + block <= max_frames; start += block) {
    std::vector<TrackMatrix> blocks;
    for (const TrackMatrix& s : seqs)
      if (s.rows() >= start + block) blocks.emplace_back(s.middleRows(start, block));
    if (blocks.empty()) break;
    out.push_back(implausible_share(blocks));
  }
  return out;
}

}  // namespace suhmo::metrics
