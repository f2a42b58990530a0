// Face plausibility: is a generated frame still a human face shape?
//
// Every frame is reduced to its *shape*: centred on its centroid, scaled to unit RMS radius and
// rotated onto the train mean shape (orthogonal 2-D Procrustes, no reflection). The mean shape
// comes from generalised Procrustes analysis of the train frames. A frame's score is the
// Euclidean distance (in those unit-radius coordinates, all 136 values) from its shape to the
// nearest shape of a reference bank of real train frames; it is implausible when that distance
// exceeds a threshold calibrated on real held-out frames: their 95th percentile, so real
// held-out data scores 5 % by construction and a deformed face scores near 100 %.
//
// Pose and scale are removed on purpose: head roll, translation and zoom are motion, not
// deformation, and are judged by the motion metrics. Yaw and pitch are not removed (they are not
// similarities in 2-D) and are covered by the bank, which holds real turned heads.
//
// Mirrored shapes: the bank also holds every bank frame mirrored with left/right relabelling
// (data::mirror_permutation), and the mean shape is fitted on both. A mirrored face is a face
// (the generator's partner transforms include that flip), the train set's yaw is lopsided for a
// few identities, and the symmetric bank stops a face turned the other way from being called
// deformed merely because the train clips happen to look one way. The threshold is calibrated
// against this same bank, so the 5 % on held-out data still holds.
//
// Cost: brute-force nearest neighbour, one (frames x 136) x (136 x bank) product; a bank of
// 2 x 3000 shapes scores ~10k frames in well under a second.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "data/landmarks.hpp"

namespace suhmo::metrics {

struct PlausibilityOptions {
  int bank_frames = 3000;        ///< train frames in the bank (evenly spread over all train frames), before mirroring
  bool mirrored = true;          ///< also put the mirrored bank frames in the bank (see the file comment)
  double quantile = 0.95;        ///< of the held-out distances, the threshold
  int procrustes_rounds = 10;    ///< generalised Procrustes iterations (converges in 3-5 on landmark data)
};

/// A frame (1 x 136) centred, scaled to unit RMS radius and rotated onto `target` (a shape of the
/// same kind). Degenerate frames (all points equal) come back as zeros.
Eigen::RowVectorXd align_shape(const Eigen::Ref<const Eigen::RowVectorXd>& frame, const Eigen::RowVectorXd& target);

/// The frame mirrored about x = 0 with left/right relabelling (a centred shape stays centred).
Eigen::RowVectorXd mirror_shape(const Eigen::Ref<const Eigen::RowVectorXd>& frame);

class PlausibilityModel {
 public:
  PlausibilityModel() = default;

  /// Generalised Procrustes mean and the reference bank from `train` (every frame of every track
  /// is a candidate; `bank_frames` of them, evenly spread, are kept). The threshold is unset
  /// (infinite) until calibrate(). Throws std::invalid_argument without train frames.
  static PlausibilityModel fit(const std::vector<TrackMatrix>& train, const PlausibilityOptions& options = {});

  /// Sets the threshold to the `quantile` of the distances of every frame of `held_out` (real
  /// frames never in the bank, e.g. the test or validation split). Throws without frames.
  void calibrate(const std::vector<TrackMatrix>& held_out);
  void set_threshold(double t) { threshold_ = t; }

  /// Distance of every frame of `seq` to the nearest bank shape (seq.rows() values).
  Eigen::VectorXd distances(const TrackMatrix& seq) const;
  /// All frames of all sequences, in order.
  Eigen::VectorXd distances(const std::vector<TrackMatrix>& seqs) const;

  /// Share (0..1) of all frames of `seqs` whose distance exceeds the threshold (NaN without frames).
  double implausible_share(const std::vector<TrackMatrix>& seqs) const;

  /// implausible_share of consecutive blocks of `block` frames (frames [k block, (k+1) block) of
  /// every sequence long enough), up to `max_frames`; stops at the first block no sequence reaches.
  std::vector<double> block_shares(const std::vector<TrackMatrix>& seqs, int block, int max_frames) const;

  bool calibrated() const;  ///< a finite threshold is set
  double threshold() const { return threshold_; }
  const Eigen::RowVectorXd& mean_shape() const { return mean_; }
  Eigen::Index bank_size() const { return bank_.rows(); }
  /// The aligned shape of one frame (what distances() compares).
  Eigen::RowVectorXd align(const Eigen::Ref<const Eigen::RowVectorXd>& frame) const { return align_shape(frame, mean_); }

 private:
  PlausibilityOptions options_;
  Eigen::RowVectorXd mean_;       // 136, unit RMS radius, centred
  Eigen::MatrixXd bank_;          // bank x 136 aligned shapes
  Eigen::VectorXd bank_norms_;    // squared norms of the bank rows
  double threshold_ = 0;
};

}  // namespace suhmo::metrics
