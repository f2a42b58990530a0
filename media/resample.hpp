// Resampling of a landmark track to a constant frame rate by linear interpolation in time.
//
// Video frames carry presentation timestamps; a 30 fps (or variable-rate) clip becomes a 25 fps
// track by evaluating the piecewise-linear interpolant of the native frames at t0 + k / fps,
// t0 = the first frame's time, for every k whose time is within the native span. Output times
// that coincide with a native frame (within 0.1 % of a period) copy it exactly, so resampling
// a track to its own constant rate is the identity. A NaN row (no face) propagates into every
// output frame that interpolates from it.
#pragma once

#include <span>

#include "data/landmarks.hpp"

namespace suhmo::media {

/// `times` (seconds, strictly increasing, one per row of `native`); throws std::invalid_argument
/// when they are not. Returns the T' x cols resampled track.
TrackMatrix resample_to_fps(const TrackMatrix& native, std::span<const double> times, double fps);

/// Fills runs of at most `max_gap` NaN rows that have finite rows on both sides by linear
/// interpolation (the dataset's rule for short detection gaps). Returns the number of rows filled.
int fill_short_gaps(TrackMatrix& track, int max_gap = 3);

/// True when every value of row r is finite.
bool row_finite(const TrackMatrix& m, Eigen::Index r);

}  // namespace suhmo::media
