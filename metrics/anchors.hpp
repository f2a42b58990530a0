// Anchors: reference scores that give the landmark-space metrics a scale. Each anchor is a
// transformation of real *train* sequences, scored against real *test* sequences with a suite
// fitted on train, so it differs from the "real" row only by the transformation:
//   real      the train windows themselves (the floor: different identities, same kind of motion)
//   static    first frame repeated                  -> caught by FMD, t-FMD, static share
//   noise     random walk of i.i.d. Gaussian point velocities at the real mean speed
//                                                   -> caught by FMD and by FLD drift
//   reversed  time-reversed real motion             -> only FLD-neutral; nothing is asserted
//   doubled   every 2nd frame (twice the speed)     -> caught by FMD and the speed ratio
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

struct AnchorRow {
  std::string name;
  MetricReport report;
  std::vector<FrechetResult> drift;  // FLD per 40-frame block out to 400 frames
};

struct AnchorOptions {
  int length = 40;        // evaluated sequence length (the paper scores 40 frames)
  int stride = 20;        // between consecutive windows cut from the real tracks
  int drift_length = 400;
  std::uint64_t seed = 1;
};

/// Fits a suite on `train` and scores every anchor against `test` (whole tracks, any length).
std::vector<AnchorRow> compute_anchors(const std::vector<TrackMatrix>& train, const std::vector<TrackMatrix>& test,
                                       const SuiteConfig& config = {}, const AnchorOptions& options = {});

/// Scores anchors with an already fitted suite (e.g. the one the eval command uses).
std::vector<AnchorRow> compute_anchors(const MetricSuite& suite, const std::vector<TrackMatrix>& train,
                                       const std::vector<TrackMatrix>& test, const AnchorOptions& options = {});

/// A plain-text table of the anchors, one row each, for printing next to results.
std::string format_anchors(const std::vector<AnchorRow>& rows);

}  // namespace suhmo::metrics
