// Loading a landmark dataset folder into memory as clean, NaN-free tracks.
//
// A dataset is a folder of .npy tracks, float32/float64, shape [T,68,2] or [T,136], with an
// optional manifest.csv (see manifest.hpp and datasets/landmarks/README.md). Missing detections
// are NaN frames (a frame counts as missing if any coordinate is NaN). They are repaired the way
// the shared data was prepared: short interior gaps are interpolated, long ones split the track,
// and NaN frames at either end are trimmed. Inf is never a tracker output, so it is an error.
#pragma once

#include <string>
#include <vector>

#include "data/landmarks.hpp"
#include "data/npy.hpp"

namespace suhmo::data {

struct NanPolicy {
  int max_interpolated_gap = 3;  // interior runs of at most this many NaN frames are interpolated
  // Pieces left by splitting at a longer gap are dropped below this length: a fragment of a few
  // frames cannot hold a training window and mostly brackets a tracking failure. (A file that
  // is not split keeps any length >= 2.)
  int min_piece_frames = 10;
};

/// One NaN-free stretch of a track file.
struct TrackPiece {
  TrackMatrix frames;
  int start_frame = 0;  // row of the input where the piece starts
};

/// Reshapes a [T,68,2] or [T,136] array into a T x 136 matrix; other shapes or T < 2 throw,
/// naming `name`.
TrackMatrix to_track_matrix(const NpyArray& array, const std::string& name);

/// Applies the NaN policy to one track (see the file comment). Throws naming `name` for Inf, a
/// track without a finite frame, or one that leaves no piece.
std::vector<TrackPiece> repair_nan_gaps(const TrackMatrix& raw, const NanPolicy& policy, const std::string& name);

/// Loads the tracks of `dir`. With a manifest (dir/manifest.csv), its rows whose split equals
/// `split` ("" or "all": every row); an unknown split is an error listing the existing ones.
/// Without one, every *.npy of the folder in name order, and any split but ""/"all" is an error.
/// A file split by a long NaN gap yields several Tracks (see Track::piece).
std::vector<Track> load_dataset(const std::string& dir, const std::string& split = "", const NanPolicy& policy = {});

}  // namespace suhmo::data
