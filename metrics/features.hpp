// Landmark normalisation and the raw features behind the landmark-space metrics:
//   FLD   (Fréchet Landmark Distance, analogue of FID): per-frame normalised landmarks;
//   FMD_tau (Fréchet Motion Distance, analogue of FVD_tau): tau-frame windows of motion;
// plus `FeatureSpace`, the PCA embedding (fitted on real train features) they share with t-FMD.
//
// Normalisation choice: a frame is centred on the centroid of its 68 points and divided by its RMS
// radius, sqrt(mean ||p - centroid||²). We prefer it to the inter-ocular distance because it averages
// over all 68 points (the eye centres rest on 12), and because yaw shrinks the IOD much faster than
// the whole face (the furious/nice clips have strong yaw, data README), which would inflate scale.
// Rotation is kept: head roll is part of the motion we want to judge.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "data/landmarks.hpp"
#include "metrics/pca.hpp"

namespace suhmo::metrics {

using FrameRef = Eigen::Ref<const Eigen::RowVectorXd>;  // one 136-wide TrackMatrix row

/// Centre and size of one frame (see the file comment).
struct FrameGeometry {
  Eigen::Vector2d centroid;
  double rms_radius = 1;
};
FrameGeometry frame_geometry(const FrameRef& frame);

/// Each frame centred on its own centroid and divided by its own RMS radius (for FLD).
TrackMatrix normalize_frames(const TrackMatrix& seq);

/// Every frame mapped with the similarity of the *first* frame, so translation and scale changes
/// within the sequence stay visible (for motion features and motion maps).
TrackMatrix normalize_by_first_frame(const TrackMatrix& seq);

/// Where a window starts: which sequence, and its first row there.
struct WindowOrigin {
  std::size_t sequence = 0;
  Eigen::Index start = 0;
};

/// The origins of the windows cut_windows cuts, in the same order.
std::vector<WindowOrigin> window_origins(const std::vector<TrackMatrix>& seqs, int length, int stride);

/// All windows of `length` frames starting every `stride` frames; shorter sequences give none.
std::vector<TrackMatrix> cut_windows(const std::vector<TrackMatrix>& seqs, int length, int stride);

/// FLD raw features: every frame of every sequence, normalised, one row each (sum T x 136).
Eigen::MatrixXd frame_features(const std::vector<TrackMatrix>& seqs);

/// FMD_tau raw features of windows with exactly `tau` frames, normalised by the first frame:
/// [velocities x_t - x_{t-1}, t = 1..tau-1 | displacements x_t - x_0, t = 1..tau-1], so
/// N x 2 (tau-1) 136. The two halves are the blocks `motion_feature_blocks` describes.
Eigen::MatrixXd motion_window_features(const std::vector<TrackMatrix>& windows, int tau);
std::vector<int> motion_feature_blocks(int tau);

/// Velocities alone: the first half of motion_window_features, N x (tau-1) 136.
Eigen::MatrixXd velocity_window_features(const std::vector<TrackMatrix>& windows, int tau);

/// Two magnitudes per window, normalised by the first frame: the RMS per-point velocity
/// sqrt(mean_t,p ||x_t,p - x_{t-1},p||²) and the RMS per-point acceleration
/// sqrt(mean_t,p ||x_{t+1},p - 2 x_t,p + x_{t-1},p||²), N x 2 (tau >= 3).
Eigen::MatrixXd motion_energy_features(const std::vector<TrackMatrix>& windows, int tau);

/// The embedding behind KMD_tau: the form of the motion and its amplitude, apart.
///   [whitened PCA scores of the velocities divided by the window's RMS speed |
///    log RMS speed, log RMS acceleration, standardised]
/// every coordinate at zero mean and unit variance on train windows.
///  - Velocities only, no displacements from the first frame: the train and test clips differ in
///    how far heads travel over a window at the same per-frame speed, and a displacement block
///    lets still or slowed motion look closer to test than real train motion does.
///  - Form divided by amplitude: the splits differ most in how much heads move, not in how;
///    dividing by the window's own RMS speed keeps the pattern (coherent head and face motion vs
///    incoherent noise) and leaves the amplitude to the two energies.
///  - Whitened scores (each component divided by its train standard deviation): the cubic kernel
///    weighs raw scores by their scale, so otherwise the first few components decide alone.
///  - Energies on a log scale: they are scale quantities (0.5x and 2x speed are equally wrong),
///    and white noise or jitter, which spreads over thousands of velocity directions and barely
///    touches the leading components, multiplies the acceleration energy of smooth motion.
///  - A window counts as still below `still_fraction` of the train median of each energy (the
///    fraction the static share uses): the energies are floored there and the form of a still
///    window is zero, so a still face is one finite point, not log(0).
class KernelMotionSpace {
 public:
  KernelMotionSpace() = default;
  static KernelMotionSpace fit(const std::vector<TrackMatrix>& train_windows, int tau, int components,
                               double still_fraction = 0.1);
  /// N x (components + 2) for windows of exactly tau frames.
  Eigen::MatrixXd embed(const std::vector<TrackMatrix>& windows) const;
  int tau() const { return tau_; }

 private:
  Eigen::MatrixXd form(const std::vector<TrackMatrix>& windows, const Eigen::MatrixXd& energy) const;
  Eigen::MatrixXd log_energy(const Eigen::MatrixXd& energy) const;

  int tau_ = 0;
  Eigen::RowVectorXd energy_floor_;       // speed, acceleration
  Pca form_pca_;
  Eigen::RowVectorXd form_sd_;
  Eigen::RowVectorXd log_energy_mean_, log_energy_sd_;
};

/// The embedding shared by all metrics: per-block weights, then PCA, then one global unit.
///  - Blocks (e.g. velocities vs displacements) are weighted to equal total variance on the training
///    features, otherwise the displacements, which accumulate over the window, would own every
///    principal component and the velocities would not count at all.
///  - Scores are divided by the RMS of the kept components' standard deviations (sqrt of the mean
///    kept eigenvalue) on train, so distances do not depend on the landmark units and a Fréchet
///    distance of 1 is about one average component's variance of real train data.
class FeatureSpace {
 public:
  FeatureSpace() = default;
  static FeatureSpace fit(const Eigen::MatrixXd& train_raw, const std::vector<int>& block_sizes, int components);
  Eigen::MatrixXd embed(const Eigen::MatrixXd& raw) const;
  const Pca& pca() const { return pca_; }

 private:
  Eigen::RowVectorXd column_weights_;
  Pca pca_;
  double unit_ = 1;
};

}  // namespace suhmo::metrics
