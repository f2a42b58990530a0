// Anchors: reference scores that give the landmark-space metrics a scale. Each anchor is a
// transformation of real *train* sequences, scored against real *test* sequences with a suite
// fitted on train, so it differs from the "real" row only by the transformation:
//   real      the train windows themselves (the floor: different identities, same kind of motion)
//   static    first frame repeated                  -> caught by FMD, KMD, t-FMD, static share
//   noise     random walk of i.i.d. Gaussian point velocities at the real mean speed
//                                                   -> caught by FMD, KMD and by FLD drift
//   reversed  time-reversed real motion             -> only FLD-neutral; nothing is asserted
//   doubled   every 2nd frame (twice the speed)     -> caught by FMD/KMD and the speed ratio
//   slowed    0.5x speed, linear interpolation      -> caught by FMD/KMD and the speed ratio
//   jittered  real + white noise at the real speed  -> caught by KMD (acceleration energy), the speed ratio (~1.5)
//   drifting  real + a random walk in the PCA space of aligned train shapes
//                                                   -> caught by the implausible share and its drift
//   frozen    real for 10 frames, then still        -> caught by FMD/KMD and the static share
// The ratios each metric gives every anchor against "real" are in docs/metrics.md.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "metrics/suite.hpp"

namespace suhmo::metrics {

/// `length` copies of the first frame.
TrackMatrix static_anchor(const TrackMatrix& seq, int length);

/// Frames in reverse order.
TrackMatrix reversed_anchor(const TrackMatrix& seq);

/// Every second frame (the motion played at twice the speed).
TrackMatrix doubled_speed_anchor(const TrackMatrix& seq);

/// A random walk of `length` frames from seq's first frame: every point moves by an independent
/// isotropic Gaussian step whose expected length is `speed` x the first frame's RMS radius.
TrackMatrix noise_anchor(const TrackMatrix& seq, int length, double speed, std::mt19937_64& rng);

/// Time-resampled at `factor` x the speed by linear interpolation: frame t of the output is the
/// input at time t * factor, for every t with t * factor <= T - 1 (0.5: twice as many frames).
TrackMatrix slowed_anchor(const TrackMatrix& seq, double factor = 0.5);

/// seq plus i.i.d. Gaussian noise on every coordinate of every frame, with sigma chosen so the
/// expected per-point step the noise alone adds, ||n_t - n_{t-1}|| = sigma sqrt(pi), is `speed` x
/// the first frame's RMS radius: white noise as fast as the real motion.
TrackMatrix jittered_anchor(const TrackMatrix& seq, double speed, std::mt19937_64& rng);

/// seq with the first `frames` frames kept and the last of them repeated to the end.
TrackMatrix frozen_anchor(const TrackMatrix& seq, int frames = 10);

/// Principal directions of aligned train shapes (plausibility.hpp coordinates), for the drifting anchor.
struct ShapeBasis {
  Eigen::RowVectorXd mean;     // the Procrustes mean shape (136)
  Eigen::MatrixXd directions;  // 136 x K, orthonormal
  Eigen::VectorXd sd;          // K standard deviations
};
ShapeBasis fit_shape_basis(const std::vector<TrackMatrix>& train, const PlausibilityModel& plausibility, int components = 10);

/// seq plus a deformation that random-walks in the K-dimensional shape space: every frame adds
/// an independent Gaussian step to the coefficients, scaled so that after 40 frames the walk's
/// expected Mahalanobis norm is `reach_at_40` (standard deviations of real shape variation). The
/// deformation (unit-radius coordinates) is mapped into each frame with that frame's own
/// similarity, so pose and motion stay real and only the face shape drifts.
TrackMatrix drifting_anchor(const TrackMatrix& seq, const ShapeBasis& basis, double reach_at_40, std::mt19937_64& rng);

struct AnchorRow {
  std::string name;
  MetricReport report;
  std::vector<FrechetResult> drift;       // FLD per 40-frame block out to 400 frames
  std::vector<double> implausible_drift;  // implausible share per 40-frame block (empty if uncalibrated)
};

struct AnchorOptions {
  int length = 40;        // evaluated sequence length (the paper scores 40 frames)
  int stride = 20;        // between consecutive windows cut from the real tracks
  int drift_length = 400;
  std::uint64_t seed = 1;
  double drift_reach = 3.0;  // drifting anchor: Mahalanobis reach after 40 frames
};

/// Fits a suite on `train` (plausibility calibrated on `test`) and scores every anchor against
/// `test` (whole tracks, any length).
std::vector<AnchorRow> compute_anchors(const std::vector<TrackMatrix>& train, const std::vector<TrackMatrix>& test,
                                       const SuiteConfig& config = {}, const AnchorOptions& options = {});

/// Scores anchors with an already fitted suite (e.g. the one the eval command uses).
std::vector<AnchorRow> compute_anchors(const MetricSuite& suite, const std::vector<TrackMatrix>& train,
                                       const std::vector<TrackMatrix>& test, const AnchorOptions& options = {});

/// A plain-text table of the anchors, one row each, for printing next to results.
std::string format_anchors(const std::vector<AnchorRow>& rows);

/// Every metric of each row divided by that of the row named `reference` ("real"), as a table.
std::string format_anchor_ratios(const std::vector<AnchorRow>& rows, const std::string& reference = "real");

}  // namespace suhmo::metrics
