// Linear-in-time resampling and short-gap filling (see resample.hpp).
#include "media/resample.hpp"

#include <cmath>
#include <stdexcept>

namespace suhmo::media {

bool row_finite(const TrackMatrix& m, Eigen::Index r) { return m.row(r).array().isFinite().all(); }

TrackMatrix resample_to_fps(const TrackMatrix& native, std::span<const double> times, double fps) {
  if (!(fps > 0) || !std::isfinite(fps)) throw std::invalid_argument("resample: fps must be positive");
  if (static_cast<Eigen::Index>(times.size()) != native.rows())
    throw std::invalid_argument("resample: one timestamp per frame is needed");
  if (native.rows() == 0) return TrackMatrix(0, native.cols());
  for (size_t i = 1; i < times.size(); ++i)
    if (!(times[i] > times[i - 1])) throw std::invalid_argument("resample: timestamps must increase strictly");
  const double period = 1.0 / fps, snap = 1e-3 * period, t0 = times.front();
  const auto count = static_cast<Eigen::Index>(std::floor((times.back() - t0 + snap) * fps)) + 1;
  TrackMatrix out(count, native.cols());
  size_t j = 0;  // native segment [times[j], times[j+1]] containing t
  for (Eigen::Index k = 0; k < count; ++k) {
    const double t = t0 + k * period;
    while (j + 1 < times.size() && times[j + 1] <= t + snap) ++j;
    if (std::abs(t - times[j]) <= snap || j + 1 == times.size()) {
      out.row(k) = native.row(j);
    } else {
      const double a = (t - times[j]) / (times[j + 1] - times[j]);
      out.row(k) = (1 - a) * native.row(j) + a * native.row(j + 1);
    }
  }
  return out;
}

int fill_short_gaps(TrackMatrix& track, int max_gap) {
  int filled = 0;
  Eigen::Index r = 0;
  while (r < track.rows()) {
    if (row_finite(track, r)) {
      ++r;
      continue;
    }
    Eigen::Index end = r;
    while (end < track.rows() && !row_finite(track, end)) ++end;
    const bool bounded = r > 0 && end < track.rows();
    if (bounded && end - r <= max_gap) {
      for (Eigen::Index i = r; i < end; ++i) {
        const double a = static_cast<double>(i - (r - 1)) / static_cast<double>(end - (r - 1));
        track.row(i) = (1 - a) * track.row(r - 1) + a * track.row(end);
      }
      filled += static_cast<int>(end - r);
    }
    r = end;
  }
  return filled;
}

}  // namespace suhmo::media
