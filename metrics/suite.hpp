// MetricSuite: the landmark-space evaluation, fitted once on real *train* data and then used to
// compare real *test* sequences with generated ones.
//
//   FLD        frame realism (analogue of FID): per-frame normalised landmarks.
//   FMD_tau    dynamics at scale tau in {10, 20, 40} (analogue of FVD_tau): motion windows.
//   t-FMD_40   motion maps of 40-frame windows (analogue of t-FID).
// Each is a Fréchet distance between Gaussians fitted to PCA scores (FeatureSpace) of the two sets.
//   KMD_tau    tau-frame windows in their own embedding (KernelMotionSpace: form of the velocities
//              and log speed / acceleration energy, all whitened on train), compared with the
//              unbiased kernel distance of KID (kernel.hpp): no small-sample bias, reported with an
//              error, and every degenerate motion anchor at >= 3x real (docs/metrics.md).
//   implausible share  frames whose shape is far from every real train face (plausibility.hpp).
// These are NOT the paper's FID/FVD/t-FID (no InceptionV3/I3D here) and their numbers are not
// comparable to Table 1; compare them with the anchors (anchors.hpp) instead.
//
// Dimensions: the test split gives ~125 windows of 40 frames (stride 20) and ~2.8k frames. A
// Fréchet distance between covariances estimated from N samples in k dimensions has a positive
// bias growing like k² / N, so k is kept small: 32 components for FLD (frames are plentiful; 32
// of 136 directions keep 99.9 % of the train variance), 16 for the window metrics.
#pragma once

#include <limits>
#include <vector>

#include "data/landmarks.hpp"
#include "metrics/features.hpp"
#include "metrics/frechet.hpp"
#include "metrics/kernel.hpp"
#include "metrics/motion_map.hpp"
#include "metrics/plausibility.hpp"

namespace suhmo::metrics {

struct SuiteConfig {
  int fld_components = 32;
  int window_components = 16;           // FMD_tau and t-FMD
  std::vector<int> fmd_taus{10, 20, 40};
  int tfmd_length = 40;
  MotionMapOptions motion_map;
  double static_fraction = 0.1;         // near-static: mean speed < 10 % of the real median
  // KMD_tau (one per fmd_taus) uses windows at stride max(1, tau / kmd_stride_divisor): the kernel
  // distance has no dimension-dependent bias, so more (overlapping) windows only lower its error.
  int kmd_stride_divisor = 4;
  int kmd_max_windows = 2000;           // per set, evenly spread (kernel matrices are windows²)
  // Whitened velocity components of the KMD embedding (KernelMotionSpace), plus its 2 energies.
  int kmd_components = 16;
  KernelOptions kernel;
  PlausibilityOptions plausibility;
};

struct KmdScore {
  int tau = 0;
  KernelDistance result;                // value and se, x kernel.scale
  long windows = 0;                     // generated windows (result.n); real windows are result.m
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
  std::vector<KmdScore> kmd;            // one per SuiteConfig::fmd_taus (absent if too few windows)
  double implausible_share = std::numeric_limits<double>::quiet_NaN();  // NaN: plausibility not calibrated
  long plausibility_frames = 0;         // generated frames that entered implausible_share
};

class MetricSuite {
 public:
  /// Fits every FeatureSpace on `real_train`. Training windows are cut with stride tau (t-FMD:
  /// stride 20): more overlap would add little information to the basis but cost eigen time.
  /// Also fits the plausibility model (mean shape, bank), left uncalibrated.
  static MetricSuite fit(const std::vector<TrackMatrix>& real_train, const SuiteConfig& config = {});
  /// fit(), then calibrate_plausibility(held_out): the usual way (held_out = test or validation).
  static MetricSuite fit(const std::vector<TrackMatrix>& real_train, const std::vector<TrackMatrix>& held_out,
                         const SuiteConfig& config = {});
  /// Sets the implausibility threshold from real frames that are not in the bank.
  void calibrate_plausibility(const std::vector<TrackMatrix>& held_out) { plausibility_.calibrate(held_out); }

  /// Compares `generated` with `real` (both: sequences of >= 40 frames, e.g. the last 40 generated
  /// frames). Window metrics use every window of tau frames with stride tau / 2 inside each
  /// sequence. A metric is skipped (FMD) or left at 0 with 0 windows (t-FMD) when either set has
  /// fewer than 2 windows.
  /// KMD and the implausible share (over every frame of `generated`) use the same two sets.
  MetricReport evaluate(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated) const;

  /// As above, but KMD compares `kmd_real` with `kmd_generated` and the implausible share counts
  /// the frames of `kmd_generated`: the kernel distance is unbiased, so it can use every sample
  /// and every real window instead of the N paired sequences the Fréchet distances need.
  MetricReport evaluate(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated,
                        const std::vector<TrackMatrix>& kmd_real, const std::vector<TrackMatrix>& kmd_generated) const;

  /// KMD_tau for every tau (windows at the dense KMD stride, capped at kmd_max_windows per set).
  std::vector<KmdScore> kmd(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated) const;
  /// KMD for one tau of SuiteConfig::fmd_taus (windows = 0 when either set has fewer than 2 windows;
  /// throws std::invalid_argument for any other tau).
  KmdScore kmd(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated, int tau) const;

  /// Implausible share of each `block`-frame block of `generated` (PlausibilityModel::block_shares).
  std::vector<double> implausible_drift(const std::vector<TrackMatrix>& generated, int block = 40, int max_frames = 400) const;

  /// FLD of consecutive blocks of `block` frames of `generated` (frames [k block, (k+1) block) of
  /// every sequence long enough) against all frames of `real`, up to `max_frames`: error
  /// accumulation over long generations shows as a rising curve.
  std::vector<FrechetResult> fld_drift(const std::vector<TrackMatrix>& real, const std::vector<TrackMatrix>& generated,
                                       int block = 40, int max_frames = 400) const;

  const SuiteConfig& config() const { return config_; }
  const PlausibilityModel& plausibility() const { return plausibility_; }

 private:
  struct WindowMetric {
    int tau;
    FeatureSpace space;               // FMD_tau
    KernelMotionSpace kernel_space;   // KMD_tau
  };

  FrechetResult fld_against(const GaussianStats& real_frames, const std::vector<TrackMatrix>& generated) const;
  GaussianStats fld_stats(const std::vector<TrackMatrix>& seqs) const;

  SuiteConfig config_;
  FeatureSpace fld_space_;
  std::vector<WindowMetric> fmd_;
  FeatureSpace tfmd_space_;
  PlausibilityModel plausibility_;
};

}  // namespace suhmo::metrics
