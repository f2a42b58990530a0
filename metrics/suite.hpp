// MetricSuite: the landmark-space evaluation, fitted once on real *train* data and then used to
// compare real *test* sequences with generated ones.
//
//   FLD        frame realism (analogue of FID): per-frame normalised landmarks.
//   FMD_tau    dynamics at scale tau in {10, 20, 40} (analogue of FVD_tau): motion windows.
//   t-FMD_40   motion maps of 40-frame windows (analogue of t-FID).
// Each is a Fréchet distance between Gaussians fitted to PCA scores (FeatureSpace) of the two sets.
// These are NOT the paper's FID/FVD/t-FID (no InceptionV3/I3D here) and their numbers are not
// comparable to Table 1; compare them with the anchors (anchors.hpp) instead.
//
// Dimensions: the test split gives ~125 windows of 40 frames (stride 20) and ~2.8k frames. A
// Fréchet distance between covariances estimated from N samples in k dimensions has a positive
// bias growing like k² / N, so k is kept small: 32 components for FLD (frames are plentiful; 32
// of 136 directions keep 99.9 % of the train variance), 16 for the window metrics.
#pragma once

#include <vector>

#include "data/landmarks.hpp"
#include "metrics/features.hpp"
#include "metrics/frechet.hpp"
#include "metrics/motion_map.hpp"

namespace suhmo::metrics {

struct SuiteConfig {
  int fld_components = 32;
  int window_components = 16;           // FMD_tau and t-FMD
  std::vector<int> fmd_taus{10, 20, 40};
  int tfmd_length = 40;
  MotionMapOptions motion_map;
  double static_fraction = 0.1;         // near-static: mean speed < 10 % of the real median
};

struct FmdScore {
  int tau = 0;
  FrechetResult result;
  long windows = 0;  // generated windows that entered the statistic
};

struct MetricReport {
  FrechetResult fld;
  std::vector<FmdScore> fmd;            // one per SuiteConfig::fmd_taus (absent if too few windows)
  FrechetResult tfmd;
  long tfmd_windows = 0;
  double speed_ratio = 0;               // mean_speed(generated) / mean_speed(real)
  double static_threshold = 0;          // speed units (RMS radii per frame)
  double static_share = 0;              // generated sequences below the threshold
  double real_static_share = 0;         // the same for the real sequences
};

class MetricSuite {
 public:
  /// Fits every FeatureSpace on `real_train`. Training windows are cut with stride tau (t-FMD:
  /// stride 20): more overlap would add little information to the basis but cost eigen time.
  static MetricSuite fit(const std::vector<TrackMatrix>& real_train, const SuiteConfig& config = {});

  /// Compares `generated` with `real` (both: sequences of >= 40 frames, e.g. the last 40 generated
  /// frames). Window metrics use every window of tau frames with stride tau / 2 inside each
  /// sequence. A metric is skipped (FMD) or left at 0 with 0 windows (t-FMD) when either set has
  /// fewer than 2 windows.
  MetricReport evaluate(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated) const;

  /// FLD of consecutive blocks of `block` frames of `generated` (frames [k block, (k+1) block) of
  /// every sequence long enough) against all frames of `real`, up to `max_frames`: error
  /// accumulation over long generations shows as a rising curve.
  std::vector<FrechetResult> fld_drift(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated,
                                       int block = 40, int max_frames = 400) const;

  const SuiteConfig& config() const { return config_; }

 private:
  struct WindowMetric {
    int tau;
    FeatureSpace space;
  };

  FrechetResult fld_against(const GaussianStats& real_frames, const std::vector<TrackMatrix>& generated) const;
  GaussianStats fld_stats(const std::vector<TrackMatrix>& seqs) const;

  SuiteConfig config_;
  FeatureSpace fld_space_;
  std::vector<WindowMetric> fmd_;
  FeatureSpace tfmd_space_;
};

}  // namespace suhmo::metrics
