// Geometry, normalisation, kinematics, mirroring, augmentation and window sampling.
#include "data/preprocess.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace suhmo::data {

namespace {

// The x and y columns of a T x 136 block, viewed as T x 68 matrices (stride 2).
using CoordView = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0,
                             Eigen::Stride<Eigen::Dynamic, 2>>;
CoordView coord(const TrackMatrix& m, int axis) {
  return CoordView(m.data() + axis, m.rows(), kNumLandmarks, Eigen::Stride<Eigen::Dynamic, 2>(m.cols(), 2));
}

// Applies p -> scale * p + offset to row t.
void map_row(TrackMatrix& m, Eigen::Index t, double scale, const Eigen::Vector2d& offset) {
  for (int i = 0; i < kNumLandmarks; ++i)
    for (int axis = 0; axis < 2; ++axis) m(t, 2 * i + axis) = scale * m(t, 2 * i + axis) + offset[axis];
}

void map_all(TrackMatrix& m, double scale, const Eigen::Vector2d& offset) {
  for (Eigen::Index t = 0; t < m.rows(); ++t) map_row(m, t, scale, offset);
}

double larger_extent(const TrackMatrix& m) {
  return std::max(coord(m, 0).maxCoeff() - coord(m, 0).minCoeff(), coord(m, 1).maxCoeff() - coord(m, 1).minCoeff());
}

double scale_for_extent(double extent) {
  if (!(extent > 0)) throw std::invalid_argument("normalise: window has zero extent (all points coincide)");
  return 1.0 / (1.1 * extent);  // 1.1x margin, as the authors' CONFER preprocessing
}

std::vector<NormMap> window_maps(const TrackMatrix& m) {
  const double scale = scale_for_extent(larger_extent(m));
  const Eigen::Vector2d centre(0.5 * (coord(m, 0).maxCoeff() + coord(m, 0).minCoeff()),
                               0.5 * (coord(m, 1).maxCoeff() + coord(m, 1).minCoeff()));
  return std::vector<NormMap>(m.rows(), NormMap{scale, Eigen::Vector2d::Constant(0.5) - scale * centre});
}

std::vector<NormMap> centred_maps(const TrackMatrix& m) {
  TrackMatrix centred = m;
  std::vector<Eigen::Vector2d> centroids(m.rows());
  for (Eigen::Index t = 0; t < m.rows(); ++t) {
    centroids[t] = landmark_mean(m.row(t), 0, kNumLandmarks - 1);
    map_row(centred, t, 1.0, -centroids[t]);
  }
  const double scale = scale_for_extent(larger_extent(centred));
  std::vector<NormMap> maps;
  for (const Eigen::Vector2d& c : centroids) maps.push_back({scale, Eigen::Vector2d::Constant(0.5) - scale * c});
  return maps;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Geometry
// ---------------------------------------------------------------------------------------------
Eigen::Vector2d landmark_mean(const FrameRef& frame, int first, int last) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int i = first; i <= last; ++i) sum += Eigen::Vector2d(frame(2 * i), frame(2 * i + 1));
  return sum / (last - first + 1);
}

double inter_ocular_distance(const FrameRef& frame) {
  return (landmark_mean(frame, 36, 41) - landmark_mean(frame, 42, 47)).norm();
}

double face_height(const FrameRef& frame) {
  double lo = frame(1), hi = frame(1);
  for (int i = 1; i < kNumLandmarks; ++i) {
    lo = std::min(lo, frame(2 * i + 1));
    hi = std::max(hi, frame(2 * i + 1));
  }
  return hi - lo;
}

Eigen::VectorXd landmark_speed(const TrackMatrix& track) {
  Eigen::VectorXd speed = Eigen::VectorXd::Zero(std::max<Eigen::Index>(track.rows() - 1, 0));
  for (Eigen::Index t = 1; t < track.rows(); ++t) {
    for (int i = 0; i < kNumLandmarks; ++i)
      speed[t - 1] += std::hypot(track(t, 2 * i) - track(t - 1, 2 * i), track(t, 2 * i + 1) - track(t - 1, 2 * i + 1));
    speed[t - 1] /= kNumLandmarks;
  }
  return speed;
}

// ---------------------------------------------------------------------------------------------
// Normalisation
// ---------------------------------------------------------------------------------------------
NormalisedWindow normalise(const TrackMatrix& pixels, Normalisation mode) {
  if (pixels.rows() == 0 || pixels.cols() != kFrameDim) throw std::invalid_argument("normalise: expected a T x 136 window, T > 0");
  NormalisedWindow out{pixels, mode == Normalisation::kWindow ? window_maps(pixels) : centred_maps(pixels)};
  for (Eigen::Index t = 0; t < out.frames.rows(); ++t) map_row(out.frames, t, out.maps[t].scale, out.maps[t].offset);
  return out;
}

TrackMatrix denormalise(const TrackMatrix& normalised, const std::vector<NormMap>& maps) {
  if (maps.empty()) throw std::invalid_argument("denormalise: no map");
  TrackMatrix out = normalised;
  for (Eigen::Index t = 0; t < out.rows(); ++t) {
    const NormMap& m = maps[std::min<std::size_t>(static_cast<std::size_t>(t), maps.size() - 1)];
    map_row(out, t, 1.0 / m.scale, -m.offset / m.scale);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Kinematics and smoothing
// ---------------------------------------------------------------------------------------------
TrackMatrix kinematics(const TrackMatrix& x, const Eigen::RowVectorXd& v0, const Eigen::RowVectorXd& a0) {
  const Eigen::Index T = x.rows(), F = x.cols();
  for (const Eigen::RowVectorXd* init : {&v0, &a0})
    if (init->size() != 0 && init->size() != F)
      throw std::invalid_argument("kinematics: initial velocity/acceleration must have " + std::to_string(F) + " entries");
  TrackMatrix out(T, 3 * F);
  if (T == 0) return out;
  out.leftCols(F) = x;
  auto vel = out.middleCols(F, F);
  auto acc = out.rightCols(F);
  vel.row(0) = v0.size() ? v0 : Eigen::RowVectorXd::Zero(F);
  acc.row(0) = a0.size() ? a0 : Eigen::RowVectorXd::Zero(F);
  for (Eigen::Index t = 1; t < T; ++t) {
    vel.row(t) = x.row(t) - x.row(t - 1);
    acc.row(t) = vel.row(t) - vel.row(t - 1);
  }
  return out;
}

TrackMatrix moving_average(const TrackMatrix& track, int n) {
  if (n < 1 || n > track.rows()) throw std::invalid_argument("moving_average: need 1 <= n <= T");
  TrackMatrix out(track.rows() - n + 1, track.cols());
  for (Eigen::Index t = 0; t < out.rows(); ++t) out.row(t) = track.middleRows(t, n).colwise().mean();
  return out;
}

// ---------------------------------------------------------------------------------------------
// Mirroring and augmentation
// ---------------------------------------------------------------------------------------------
const std::array<int, kNumLandmarks>& mirror_permutation() {
  static const std::array<int, kNumLandmarks> perm = [] {
    std::array<int, kNumLandmarks> p{};
    for (int i = 0; i < kNumLandmarks; ++i) p[i] = i;
    const auto swap = [&](int a, int b) {
      p[a] = b;
      p[b] = a;
    };
    for (int i = 0; i < 8; ++i) swap(i, 16 - i);       // jaw, 8 (chin) fixed
    for (int i = 0; i < 5; ++i) swap(17 + i, 26 - i);  // brows
    swap(31, 35), swap(32, 34);                        // lower nose; bridge 27-30 and tip 33 fixed
    swap(36, 45), swap(37, 44), swap(38, 43), swap(39, 42), swap(40, 47), swap(41, 46);  // eyes
    swap(48, 54), swap(49, 53), swap(50, 52), swap(55, 59), swap(56, 58);  // outer lip; 51, 57 fixed
    swap(60, 64), swap(61, 63), swap(65, 67);                              // inner lip; 62, 66 fixed
    return p;
  }();
  return perm;
}

void mirror(TrackMatrix& track, double axis_x) {
  const auto& perm = mirror_permutation();
  const TrackMatrix in = track;
  for (int i = 0; i < kNumLandmarks; ++i) {
    track.col(2 * i) = 2 * axis_x - in.col(2 * perm[i]).array();
    track.col(2 * i + 1) = in.col(2 * perm[i] + 1);
  }
}

void augment(TrackMatrix& w, Rng& rng, const AugmentOptions& opt) {
  if (opt.rescale) {
    double mean_height = 0;
    for (Eigen::Index t = 0; t < w.rows(); ++t) mean_height += face_height(w.row(t));
    mean_height /= static_cast<double>(w.rows());
    const double lo = mean_height > 0 ? std::min(1.0, opt.min_face_height / mean_height) : 1.0;
    const double s = uniform(rng, lo, 1.0);
    map_all(w, s, Eigen::Vector2d::Constant(0.5 * (1 - s)));
  }
  if (opt.translate) {
    Eigen::Vector2d shift;
    for (int axis = 0; axis < 2; ++axis) {
      const double lo = -coord(w, axis).minCoeff(), hi = 0.99 - coord(w, axis).maxCoeff();
      // A window wider than the frame cannot be kept inside; centre it rather than fail.
      shift[axis] = lo <= hi ? uniform(rng, lo, hi) : 0.5 * (lo + hi);
    }
    map_all(w, 1.0, shift);
  }
  if (bernoulli(rng, opt.mirror_probability)) mirror(w, 0.5);
}

// ---------------------------------------------------------------------------------------------
// WindowSampler
// ---------------------------------------------------------------------------------------------
WindowSampler::WindowSampler(std::vector<Track> tracks, SamplerOptions options)
    : tracks_(std::move(tracks)), options_(options) {
  if (options_.obs_len < 1 || options_.pred_len < 1 || options_.smoothing < 1)
    throw std::invalid_argument("WindowSampler: obs_len, pred_len and smoothing must be >= 1");
  std::uint64_t total = 0;
  for (std::size_t i = 0; i < tracks_.size(); ++i) cumulative_starts_.push_back(total += starts_in(i));
  if (total == 0)
    throw std::invalid_argument("WindowSampler: no track has the " + std::to_string(raw_length()) +
                                " frames a window needs");
}

std::uint64_t WindowSampler::starts_in(std::size_t track) const {
  const Eigen::Index n = tracks_[track].frames.rows();
  return n >= raw_length() ? static_cast<std::uint64_t>(n - raw_length() + 1) : 0;
}

WindowSampler::Start WindowSampler::draw_start(Rng& rng) const {
  const std::uint64_t k = uniform_index(rng, num_starts());
  const std::size_t track = static_cast<std::size_t>(
      std::upper_bound(cumulative_starts_.begin(), cumulative_starts_.end(), k) - cumulative_starts_.begin());
  const std::uint64_t before = track == 0 ? 0 : cumulative_starts_[track - 1];
  return {track, static_cast<Eigen::Index>(k - before)};
}

WindowSampler::Start WindowSampler::draw_start_in(std::size_t track, Rng& rng) const {
  return {track, static_cast<Eigen::Index>(uniform_index(rng, starts_in(track)))};
}

TrackMatrix WindowSampler::make_window(const Start& start, Rng& rng) const {
  const TrackMatrix raw = tracks_[start.track].frames.middleRows(start.row, raw_length());
  TrackMatrix w = normalise(moving_average(raw, options_.smoothing), options_.normalisation).frames;
  if (options_.augment) augment(w, rng, options_.augmentation);
  return w;
}

std::vector<TrackMatrix> WindowSampler::sample(int batch, Rng& rng) const {
  if (batch <= 0 || batch % 2 != 0) throw std::invalid_argument("WindowSampler::sample: batch must be even and > 0");
  std::vector<TrackMatrix> out;
  out.reserve(static_cast<std::size_t>(batch));
  for (int k = 0; k < batch / 2; ++k) {
    const Start first = draw_start(rng);
    const Start second = options_.pairs == PairMode::kSameTrack ? draw_start_in(first.track, rng) : draw_start(rng);
    out.push_back(make_window(first, rng));
    out.push_back(make_window(second, rng));
  }
  return out;
}

}  // namespace suhmo::data
