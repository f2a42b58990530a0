// Speed, near-static share and diversity (see motion_stats.hpp).
#include "metrics/motion_stats.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "metrics/features.hpp"
#include "metrics/plausibility.hpp"

namespace suhmo::metrics {
namespace {

// Mean over points of the 2-D distance between two frames (or displacement rows).
double mean_point_distance(const FrameRef& a, const FrameRef& b) {
  double sum = 0;
  for (int p = 0; p < kNumLandmarks; ++p) sum += std::hypot(a(2 * p) - b(2 * p), a(2 * p + 1) - b(2 * p + 1));
  return sum / kNumLandmarks;
}

// d(t) = (x_t - x_0) / rms_radius(x_0); the centroid cancels, only the scale matters.
TrackMatrix displacements(const TrackMatrix& seq) {
  const TrackMatrix n = normalize_by_first_frame(seq);
  return n.rowwise() - n.row(0);
}

// Mean over frames of the per-frame distance between two displacement trajectories.
double trajectory_distance(const TrackMatrix& a, const TrackMatrix& b) {
  const Eigen::Index t = std::min(a.rows(), b.rows());
  double sum = 0;
  for (Eigen::Index k = 0; k < t; ++k) sum += mean_point_distance(a.row(k), b.row(k));
  return t > 0 ? sum / static_cast<double>(t) : 0.0;
}

}  // namespace

Eigen::VectorXd frame_speeds(const TrackMatrix& seq) {
  const Eigen::Index steps = std::max<Eigen::Index>(seq.rows() - 1, 0);
  Eigen::VectorXd v(steps);
  for (Eigen::Index t = 1; t <= steps; ++t)
    v(t - 1) = mean_point_distance(seq.row(t), seq.row(t - 1)) / frame_geometry(seq.row(t)).rms_radius;
  return v;
}

double sequence_speed(const TrackMatrix& seq) {
  const Eigen::VectorXd v = frame_speeds(seq);
  return v.size() > 0 ? v.mean() : 0.0;
}

double mean_speed(const std::vector<TrackMatrix>& seqs) {
  double sum = 0;
  Eigen::Index steps = 0;
  for (const TrackMatrix& s : seqs) {
    const Eigen::VectorXd v = frame_speeds(s);
    sum += v.sum();
    steps += v.size();
  }
  return steps > 0 ? sum / static_cast<double>(steps) : 0.0;
}

double static_threshold(const std::vector<TrackMatrix>& real, double fraction) {
  if (real.empty()) throw std::invalid_argument("static_threshold: no real sequences");
  std::vector<double> speeds;
  for (const TrackMatrix& s : real) speeds.push_back(sequence_speed(s));
  const auto mid = speeds.begin() + static_cast<std::ptrdiff_t>(speeds.size() / 2);
  std::nth_element(speeds.begin(), mid, speeds.end());
  return fraction * *mid;
}

double static_share(const std::vector<TrackMatrix>& seqs, double threshold) {
  if (seqs.empty()) return 0.0;
  const auto n = std::count_if(seqs.begin(), seqs.end(),
                               [threshold](const TrackMatrix& s) { return sequence_speed(s) < threshold; });
  return static_cast<double>(n) / static_cast<double>(seqs.size());
}

double motion_spread(const std::vector<TrackMatrix>& seqs) {
  std::vector<TrackMatrix> d;
  for (const TrackMatrix& s : seqs) d.push_back(displacements(s));
  const long n = static_cast<long>(d.size());
  double sum = 0;
#pragma omp parallel for reduction(+ : sum) schedule(dynamic)
  for (long i = 0; i < n; ++i)
    for (long j = i + 1; j < n; ++j) sum += trajectory_distance(d[i], d[j]);
  const double pairs = 0.5 * static_cast<double>(n) * static_cast<double>(n - 1);
  return pairs > 0 ? sum / pairs : 0.0;
}

Diversity diversity(const std::vector<std::vector<TrackMatrix>>& groups, const std::vector<TrackMatrix>& real) {
  Diversity d;
  int used = 0;
  for (const auto& g : groups) {
    if (g.size() < 2) continue;
    d.generated += motion_spread(g);
    ++used;
  }
  if (used > 0) d.generated /= used;
  d.real = motion_spread(real);
  d.ratio = d.real > 0 ? d.generated / d.real : 0.0;
  return d;
}

double reference_collapse(const std::vector<std::vector<TrackMatrix>>& groups, const Eigen::RowVectorXd& mean_shape, int from, int to) {
  if (groups.size() < 2) throw std::invalid_argument("reference_collapse: needs at least 2 references");
  if (from < 1 || to <= from) throw std::invalid_argument("reference_collapse: needs 1 <= from < to");
  std::vector<Eigen::RowVectorXd> offsets;
  for (const std::vector<TrackMatrix>& g : groups) {
    Eigen::RowVectorXd sum = Eigen::RowVectorXd::Zero(mean_shape.size());
    double count = 0;
    for (const TrackMatrix& s : g) {
      if (s.rows() < to) throw std::invalid_argument("reference_collapse: a sequence is shorter than " + std::to_string(to) + " frames");
      const Eigen::RowVectorXd reference = align_shape(s.row(0), mean_shape);
      for (int t = from; t < to; ++t) sum += align_shape(s.row(t), mean_shape) - reference, count += 1;
    }
    if (count == 0) throw std::invalid_argument("reference_collapse: a reference has no sequence");
    offsets.push_back(sum / count);
  }
  double total = 0, pairs = 0;
  for (std::size_t a = 0; a < offsets.size(); ++a)
    for (std::size_t b = a + 1; b < offsets.size(); ++b) {
      const double norms = offsets[a].norm() * offsets[b].norm();
      total += norms > 0 ? offsets[a].dot(offsets[b]) / norms : 0.0;
      pairs += 1;
    }
  return total / pairs;
}

}  // namespace suhmo::metrics
