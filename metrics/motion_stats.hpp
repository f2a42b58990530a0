// Motion statistics reported next to the Fréchet metrics: speed ratio, share of near-static
// sequences, and diversity. All use the normalisation of features.hpp (RMS radius units), so
// numbers are comparable across sources with different pixel scales.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "data/landmarks.hpp"

namespace suhmo::metrics {

/// Per-step speed of a sequence (T - 1 values): mean over the 68 points of ||x_t - x_{t-1}||,
/// divided by the RMS radius of frame t.
Eigen::VectorXd frame_speeds(const TrackMatrix& seq);

/// Mean of frame_speeds over one sequence (0 for fewer than 2 frames).
double sequence_speed(const TrackMatrix& seq);

/// Mean of frame_speeds over all steps of all sequences (each step counts once).
double mean_speed(const std::vector<TrackMatrix>& seqs);

/// "Near-static" threshold: `fraction` x the median over real sequences of their mean speed.
double static_threshold(const std::vector<TrackMatrix>& real, double fraction);

/// Share (0..1) of sequences whose mean speed is below `threshold`.
double static_share(const std::vector<TrackMatrix>& seqs, double threshold);

/// Spread of a set of motions: the mean over pairs (i < j) of the mean over frames and points of
/// ||d_i(t) - d_j(t)||, where d(t) = (x_t - x_0) / rms_radius(x_0) is the displacement from the
/// sequence's own first frame, over the first min(T_i, T_j) frames.
/// For samples generated from one reference (shared x_0) this is their mean pairwise distance; for
/// real windows with different starts it measures how far apart two real motions would end up
/// from a common start, which is the yardstick the generated spread is compared to.
double motion_spread(const std::vector<TrackMatrix>& seqs);

struct Diversity {
  double generated = 0;  // mean over reference groups of motion_spread(group)
  double real = 0;       // motion_spread(real windows)
  double ratio = 0;      // generated / real: ~1 as diverse as real motion, ~0 mode collapse
};

/// `groups[r]` holds several sequences generated from the same reference r (groups of one are skipped).
/// `real` should be real windows of the generated length.
Diversity diversity(const std::vector<std::vector<TrackMatrix>>& groups, const std::vector<TrackMatrix>& real);

/// Collapse across references: whether a generator moves every face the same way. A reference's
/// offset is the mean, over its group's sequences (row 0 of each is the reference) and frames
/// [from, to), of the aligned shape minus the aligned reference (align_shape onto `mean_shape`, so
/// translation, scale and rotation do not count); the score is the mean cosine between the
/// offsets of every pair of references. Real motion from different references scores about 0
/// (their expressions change in unrelated directions); a generator that moves every face to one
/// expression about 1. Throws std::invalid_argument for fewer than 2 groups or short sequences.
double reference_collapse(const std::vector<std::vector<TrackMatrix>>& groups, const Eigen::RowVectorXd& mean_shape, int from, int to);

/// The frames collapse across references is measured over in drift generations of `drift_frames`
/// frames after the reference: their second half, [from, to). eval (test split) and the validation
/// scorer both use it, so their collapse columns compare.
struct FrameRange {
  int from, to;
};
inline FrameRange collapse_frames(int drift_frames) { return {drift_frames / 2 > 1 ? drift_frames / 2 : 1, drift_frames + 1}; }

}  // namespace suhmo::metrics
