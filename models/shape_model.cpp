#include "models/shape_model.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "data/preprocess.hpp"

SUHMO_BEGIN
namespace models {

namespace {
Eigen::Vector2d centroid(const Eigen::RowVectorXd& x) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  const Eigen::Index n = x.size() / 2;
  for (Eigen::Index i = 0; i < n; ++i) c += Eigen::Vector2d(x[2 * i], x[2 * i + 1]);
  return c / static_cast<double>(n);
}

/// e^s R(θ) x + t on interleaved points.
Eigen::RowVectorXd transform(const Eigen::RowVectorXd& x, double log_scale, double angle, double tx, double ty) {
  const double e = std::exp(log_scale), c = e * std::cos(angle), s = e * std::sin(angle);
  Eigen::RowVectorXd y(x.size());
  for (Eigen::Index i = 0; i < x.size() / 2; ++i) {
    y[2 * i] = c * x[2 * i] - s * x[2 * i + 1] + tx;
    y[2 * i + 1] = s * x[2 * i] + c * x[2 * i + 1] + ty;
  }
  return y;
}

/// The angle of the rotation mapping `from` onto `to` (both centred) in least squares.
double rotation_between(const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to) {
  double dot = 0, cross = 0;
  for (Eigen::Index i = 0; i < from.size() / 2; ++i) {
    dot += from[2 * i] * to[2 * i] + from[2 * i + 1] * to[2 * i + 1];
    cross += from[2 * i] * to[2 * i + 1] - from[2 * i + 1] * to[2 * i];
  }
  return std::atan2(cross, dot);
}

/// Centred, unit RMS radius (about the centroid).
Eigen::RowVectorXd unit_shape(const Eigen::RowVectorXd& x) {
  const Eigen::Vector2d c = centroid(x);
  Eigen::RowVectorXd z = x;
  for (Eigen::Index i = 0; i < x.size() / 2; ++i) z[2 * i] -= c.x(), z[2 * i + 1] -= c.y();
  const double rms = std::sqrt(z.squaredNorm() / static_cast<double>(x.size() / 2));
  if (!(rms > 0)) throw std::invalid_argument("shape model: a frame has all its points in one place");
  return z / rms;
}
}  // namespace

ShapePose pose_of(const Eigen::RowVectorXd& shape, const Eigen::RowVectorXd& template_shape) {
  const Eigen::Vector2d c = centroid(shape);
  Eigen::RowVectorXd z = shape;
  for (Eigen::Index i = 0; i < shape.size() / 2; ++i) z[2 * i] -= c.x(), z[2 * i + 1] -= c.y();
  const double rms = std::sqrt(z.squaredNorm() / static_cast<double>(shape.size() / 2));
  if (!(rms > 0)) throw std::invalid_argument("pose_of: a shape has all its points in one place");
  return {std::log(rms), rotation_between(template_shape, z), c.x(), c.y()};
}

Eigen::RowVectorXd shape_in_pose_frame(const Eigen::RowVectorXd& shape, const ShapePose& p) {
  // The inverse similarity: translate by −t, then scale e^−s and rotate by −θ.
  const Eigen::RowVectorXd moved = transform(shape, 0, 0, -p.tx, -p.ty);
  return transform(moved, -p.log_scale, -p.angle, 0, 0);
}

Eigen::RowVectorXd shape_from_pose_frame(const Eigen::RowVectorXd& u, const ShapePose& p) {
  return transform(u, p.log_scale, p.angle, p.tx, p.ty);
}

ShapeModel estimate_shape_model(const std::vector<TrackMatrix>& tracks, int modes, int frame_stride) {
  if (modes < 1 || modes > kFrameDim) throw std::invalid_argument("shape model: modes must be in [1, 136]");
  if (frame_stride < 1) throw std::invalid_argument("shape model: frame_stride must be >= 1");
  // Unit shapes of every kept frame, grouped by track (a mirrored copy counts as its own track).
  std::vector<std::vector<Eigen::RowVectorXd>> groups;
  std::vector<std::vector<double>> log_scales;  // per group, of the kept frames
  for (const TrackMatrix& t : tracks)
    for (int mirrored = 0; mirrored < 2; ++mirrored) {
      TrackMatrix frames = t;
      if (mirrored) data::mirror(frames, 0.0);
      std::vector<Eigen::RowVectorXd> g;
      std::vector<double> scales;
      for (Eigen::Index r = 0; r < frames.rows(); r += frame_stride)
        if (frames.row(r).allFinite()) {
          g.push_back(unit_shape(frames.row(r)));
          scales.push_back(pose_of(frames.row(r), g.back()).log_scale);  // the template's rotation is irrelevant here
        }
      if (!g.empty()) groups.push_back(std::move(g)), log_scales.push_back(std::move(scales));
    }
  if (groups.empty()) throw std::invalid_argument("shape model: no finite frames");

  // Generalised Procrustes: align every frame to the mean, recompute the mean, a few rounds.
  Eigen::RowVectorXd mean = groups[0][0];
  auto aligned = [&](const Eigen::RowVectorXd& u) { return transform(u, 0, rotation_between(u, mean), 0, 0); };
  for (int round = 0; round < 4; ++round) {
    Eigen::RowVectorXd sum = Eigen::RowVectorXd::Zero(kFrameDim);
    double count = 0;
    for (const auto& g : groups)
      for (const Eigen::RowVectorXd& u : g) sum += aligned(u), count += 1;
    mean = unit_shape(sum / count);
  }

  Eigen::MatrixXd moment = Eigen::MatrixXd::Zero(kFrameDim, kFrameDim);
  std::vector<Eigen::RowVectorXd> track_means;
  double count = 0, scale_variance = 0, angle_variance = 0;
  for (std::size_t gi = 0; gi < groups.size(); ++gi) {
    const auto& g = groups[gi];
    const double n = static_cast<double>(g.size());
    double scale_mean = 0, angle_mean = 0;
    std::vector<double> angles;
    for (std::size_t i = 0; i < g.size(); ++i) {
      angles.push_back(rotation_between(mean, g[i]));
      scale_mean += log_scales[gi][i] / n, angle_mean += angles.back() / n;
    }
    for (std::size_t i = 0; i < g.size(); ++i)
      scale_variance += std::pow(log_scales[gi][i] - scale_mean, 2), angle_variance += std::pow(angles[i] - angle_mean, 2);
    std::vector<Eigen::RowVectorXd> a;
    Eigen::RowVectorXd own_mean = Eigen::RowVectorXd::Zero(kFrameDim);
    for (const Eigen::RowVectorXd& u : g) a.push_back(aligned(u)), own_mean += a.back();
    own_mean /= static_cast<double>(a.size());
    track_means.push_back(own_mean);
    for (const Eigen::RowVectorXd& x : a) {
      const Eigen::VectorXd d = (x - own_mean).transpose();
      moment.noalias() += d * d.transpose();
      count += 1;
    }
  }
  moment /= count;
  const double log_scale_spread = std::sqrt(scale_variance / count), angle_spread = std::sqrt(angle_variance / count);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(moment);  // ascending
  ShapeModel m;
  m.mean_shape = mean;
  m.basis.resize(kFrameDim, modes);
  double kept = 0;
  for (int k = 0; k < modes; ++k) {
    const Eigen::Index column = kFrameDim - 1 - k;
    const double variance = std::max(0.0, eig.eigenvalues()[column]);
    m.basis.col(k) = eig.eigenvectors().col(column) * std::sqrt(variance);
    kept += variance;
  }
  const double total = eig.eigenvalues().cwiseMax(0.0).sum();
  m.explained = total > 0 ? kept / total : 0;
  m.log_scale_spread = log_scale_spread;
  m.angle_spread = angle_spread;
  m.identity_spread = Eigen::RowVectorXd::Zero(modes);
  for (const Eigen::RowVectorXd& own : track_means)
    m.identity_spread += expression_coefficients(own - mean, m.basis).array().square().matrix();
  m.identity_spread = (m.identity_spread / static_cast<double>(track_means.size())).array().sqrt().matrix();
  return m;
}

Eigen::RowVectorXd expression_coefficients(const Eigen::RowVectorXd& deviation, const Eigen::MatrixXd& basis) {
  Eigen::RowVectorXd c(basis.cols());
  for (Eigen::Index k = 0; k < basis.cols(); ++k) {
    const double norm = basis.col(k).squaredNorm();
    c[k] = norm > 0 ? deviation.dot(basis.col(k).transpose()) / norm : 0.0;
  }
  return c;
}

Eigen::MatrixXd coefficient_range(const std::vector<TrackMatrix>& tracks, const ShapeModel& model, double quantile,
                                  int frame_stride) {
  if (!(quantile >= 0 && quantile < 0.5)) throw std::invalid_argument("coefficient_range: quantile must be in [0, 0.5)");
  if (frame_stride < 1) throw std::invalid_argument("coefficient_range: frame_stride must be >= 1");
  const Eigen::Index K = model.basis.cols();
  std::vector<std::vector<double>> values(static_cast<std::size_t>(K));
  for (const TrackMatrix& t : tracks)
    for (int mirrored = 0; mirrored < 2; ++mirrored) {
      TrackMatrix frames = t;
      if (mirrored) data::mirror(frames, 0.0);
      for (Eigen::Index r = 0; r < frames.rows(); r += frame_stride) {
        if (!frames.row(r).allFinite()) continue;
        const Eigen::RowVectorXd u = unit_shape(frames.row(r));
        const Eigen::RowVectorXd aligned = transform(u, 0, rotation_between(u, model.mean_shape), 0, 0);
        const Eigen::RowVectorXd c = expression_coefficients(aligned - model.mean_shape, model.basis);
        for (Eigen::Index k = 0; k < K; ++k) values[static_cast<std::size_t>(k)].push_back(c[k]);
      }
    }
  if (values.empty() || values[0].empty()) throw std::invalid_argument("coefficient_range: no finite frames");
  Eigen::MatrixXd range(2, K);
  for (Eigen::Index k = 0; k < K; ++k) {
    std::vector<double>& v = values[static_cast<std::size_t>(k)];
    const auto at = [&](double q) {
      const auto i = static_cast<std::ptrdiff_t>(std::floor(q * static_cast<double>(v.size() - 1)));
      std::nth_element(v.begin(), v.begin() + i, v.end());
      return v[static_cast<std::size_t>(i)];
    };
    range(0, k) = at(quantile);
    range(1, k) = at(1 - quantile);
  }
  return range;
}

Eigen::RowVectorXd expression_share(const ShapeModel& model) {
  return (1.0 + model.identity_spread.array().square()).inverse().matrix();
}

PoseExpression fit_pose_expression(const Eigen::RowVectorXd& frame, const Eigen::RowVectorXd& reference,
                                   const Eigen::MatrixXd& basis, int rounds) {
  PoseExpression f;
  f.coefficients = Eigen::VectorXd::Zero(basis.cols());
  for (int round = 0; round < rounds; ++round) {
    const Eigen::RowVectorXd shape = reference + (basis * f.coefficients).transpose();
    // The shape's own centroid is zero (S and E's columns are centred), so t is the frame's
    // centroid; the scale is a least-squares fit, not the frame's RMS radius, since S + E c need
    // not have unit radius.
    const Eigen::Vector2d c = centroid(frame);
    Eigen::RowVectorXd z = frame;
    for (Eigen::Index i = 0; i < frame.size() / 2; ++i) z[2 * i] -= c.x(), z[2 * i + 1] -= c.y();
    const double angle = rotation_between(shape, z);
    const Eigen::RowVectorXd rotated = transform(shape, 0, angle, 0, 0);
    const double scale = rotated.dot(z) / shape.squaredNorm();
    f.pose = {std::log(std::max(scale, 1e-12)), angle, c.x(), c.y()};
    const Eigen::RowVectorXd residual = shape_in_pose_frame(frame, f.pose) - reference;
    f.coefficients = expression_coefficients(residual, basis).transpose();
  }
  return f;
}

Eigen::RowVectorXd pose_expression_step_spread(const std::vector<TrackMatrix>& windows, const Eigen::RowVectorXd& mean_shape,
                                               const Eigen::MatrixXd& basis) {
  const Eigen::Index K = basis.cols();
  auto state = [&](const Eigen::RowVectorXd& frame, const Eigen::RowVectorXd& reference) {
    const PoseExpression f = fit_pose_expression(frame, reference, basis);
    Eigen::RowVectorXd p(4 + K);
    p.head(4) << f.pose.log_scale, f.pose.angle, f.pose.tx, f.pose.ty;
    p.tail(K) = f.coefficients.transpose();
    return p;
  };
  Eigen::RowVectorXd sum_squares = Eigen::RowVectorXd::Zero(4 + K);
  double steps = 0;
  for (const TrackMatrix& w : windows) {
    if (w.rows() < 2) continue;
    const Eigen::RowVectorXd first = w.row(0);
    const Eigen::RowVectorXd reference = shape_in_pose_frame(first, pose_of(first, mean_shape));
    Eigen::RowVectorXd previous = state(first, reference);
    for (Eigen::Index t = 1; t < w.rows(); ++t) {
      const Eigen::RowVectorXd current = state(w.row(t), reference);
      sum_squares += (current - previous).array().square().matrix();
      steps += 1;
      previous = current;
    }
  }
  if (steps == 0) throw std::invalid_argument("pose_expression_step_spread: no window has two frames");
  Eigen::RowVectorXd spread = (sum_squares / steps).array().sqrt().matrix();
  if (!(spread.maxCoeff() > 0)) throw std::invalid_argument("pose_expression_step_spread: the windows do not move");
  return spread.cwiseMax(1e-3 * spread.maxCoeff());
}

}  // namespace models
SUHMO_END
