// Turning landmark tracks into training windows: face geometry measures, normalisation to the
// unit square (and back to pixels), the kinematic features [pos | vel | acc], temporal
// smoothing, mirroring with left/right relabelling, augmentation, and the window sampler.
//
// All functions work on T x 136 matrices (x0,y0,...,x67,y67 per row, see landmarks.hpp).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "data/landmarks.hpp"
#include "data/random.hpp"

namespace suhmo::data {

// ---------------------------------------------------------------------------------------------
// Geometry of one frame (a 1 x 136 row) and of a track
// ---------------------------------------------------------------------------------------------
using FrameRef = Eigen::Ref<const Eigen::RowVectorXd>;

/// Mean position of landmarks first..last (inclusive).
Eigen::Vector2d landmark_mean(const FrameRef& frame, int first, int last);

/// Distance between the eye centres, mean(36-41) and mean(42-47).
double inter_ocular_distance(const FrameRef& frame);

/// Vertical extent (max y - min y) of the 68 points.
double face_height(const FrameRef& frame);

/// Per-frame mean landmark speed: entry t-1 is the mean over the 68 points of |p_t - p_{t-1}|
/// (Euclidean), t = 1..T-1. Same units as the input, per frame.
Eigen::VectorXd landmark_speed(const TrackMatrix& track);

// ---------------------------------------------------------------------------------------------
// Normalisation
// ---------------------------------------------------------------------------------------------
enum class Normalisation {
  // CONFER (spec §1.2 step 4), the default: ONE similarity map per window, so head translation
  // is kept. The window's bounding square (side = larger extent over all frames and points),
  // enlarged 1.1x, maps to [0,1]^2; coordinates land in about [0.045, 0.955].
  kWindow,
  // VoxCeleb2-like (spec §1.5, where faces come pre-centred): every frame translated so its
  // centroid is at (0.5, 0.5), with one scale per window (1.1x the largest centred extent -> 1).
  // Removes head translation from the data.
  kPerFrameCentred,
};

/// normalised = scale * pixel + offset, per axis.
struct NormMap {
  double scale = 1;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
};

struct NormalisedWindow {
  TrackMatrix frames;
  std::vector<NormMap> maps;  // one per frame (all equal for Normalisation::kWindow)
};

/// Throws std::invalid_argument for an empty or degenerate (zero-extent) window.
NormalisedWindow normalise(const TrackMatrix& pixels, Normalisation mode = Normalisation::kWindow);

/// Inverse of normalise, to draw generated output in pixels. A sequence longer than `maps` (an
/// observed window followed by a generated continuation) reuses the last map for the extra
/// frames: a generated frame has no tracked centroid of its own to restore.
TrackMatrix denormalise(const TrackMatrix& normalised, const std::vector<NormMap>& maps);

// ---------------------------------------------------------------------------------------------
// Kinematics and smoothing
// ---------------------------------------------------------------------------------------------
/// The ONE definition of the kinematic features, used for real and generated sequences alike:
///   vel_t = x_t - x_{t-1},   acc_t = vel_t - vel_{t-1}     (backward differences, per frame)
/// and returns T x 408 rows [pos | vel | acc]. Frame 0 has no predecessor, so the caller gives
/// its velocity `v0` and acceleration `a0` (1 x 136; empty = zero). For exact derivatives of a
/// window cut from a longer track, pass two extra leading frames and drop the first two rows.
///
/// Why a single definition: the authors (spec §9.4) fed the discriminators a 3-frame smoothed
/// velocity (x_t - x_{t-3})/3 for real data but the raw one-step velocity of the generator for
/// fake data, so a discriminator could separate real from fake by the feature definition alone
/// instead of by the motion. Smoothing, if wanted, is applied to the positions (moving_average)
/// before this function, which keeps vel and acc exact differences of the positions D sees.
TrackMatrix kinematics(const TrackMatrix& positions, const Eigen::RowVectorXd& v0 = {},
                       const Eigen::RowVectorXd& a0 = {});

/// Causal moving average over n consecutive frames (the authors' low-pass filter uses n = 2):
/// row t = mean of rows t..t+n-1; the result has T - n + 1 rows. n = 1 copies.
TrackMatrix moving_average(const TrackMatrix& track, int n);

// ---------------------------------------------------------------------------------------------
// Mirroring and augmentation
// ---------------------------------------------------------------------------------------------
/// The iBUG 68-point left/right correspondence: perm[i] is the landmark that plays i's role in
/// the mirrored face (an involution: perm[perm[i]] == i).
const std::array<int, kNumLandmarks>& mirror_permutation();

/// Reflects x about `axis_x` AND relabels the landmarks with mirror_permutation(), so that index
/// 36-41 is still the subject's right eye (image left in a frontal face) after the flip. The
/// authors flip x only (spec §9.11), which turns every mirrored face into an anatomically
/// impossible one (left and right eye labels swapped) that the real data never shows.
void mirror(TrackMatrix& track, double axis_x);

struct AugmentOptions {
  // Random rescale about the image centre (0.5, 0.5) by s ~ U(min(1, min_face_height / h), 1),
  // h = the window's mean face height (spec §1.4, range_low = 0.4). After kWindow normalisation
  // h is about 0.6-0.9, so faces shrink to no less than 0.4 of the frame height: small enough to
  // leave room for translation, large enough to remain a face-filling crop like the real data.
  bool rescale = true;
  double min_face_height = 0.4;
  // Random translation, constant over the window, keeping every point inside [0, 0.99]^2.
  bool translate = true;
  // Mirror about x = 0.5 (with relabelling, see mirror()).
  double mirror_probability = 0.5;
};

/// Augments one normalised window in place (training only), drawing from `rng`.
void augment(TrackMatrix& window, Rng& rng, const AugmentOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Training windows
// ---------------------------------------------------------------------------------------------
enum class PairMode {
  kRandom,     // the two members of a pair are independent windows (default; spec §1.5)
  kSameTrack,  // both members come from the same track (different random starts)
};

struct SamplerOptions {
  int obs_len = 5;    // observed frames (include any frame used only as derivative history)
  int pred_len = 40;  // frames to predict
  // Positions are smoothed by moving_average(smoothing) before normalisation; 1 = off. Default
  // 2 (the authors' filter): the dlib tracks carry ~0.5 px per-frame jitter (data README), most
  // of the median speed of calm clips, which a motion model would otherwise learn to imitate.
  int smoothing = 2;
  Normalisation normalisation = Normalisation::kWindow;
  PairMode pairs = PairMode::kRandom;
  bool augment = false;  // training only
  AugmentOptions augmentation;
};

/// Draws training windows of L = obs_len + pred_len frames at uniformly random start positions
/// over all tracks: every valid start of every track is equally likely, so a track contributes
/// in proportion to its number of starts. Deterministic for a given rng state.
class WindowSampler {
 public:
  /// Throws std::invalid_argument for bad options or when no track is long enough.
  WindowSampler(std::vector<Track> tracks, SamplerOptions options = {});

  int window_length() const { return options_.obs_len + options_.pred_len; }
  std::uint64_t num_starts() const { return cumulative_starts_.empty() ? 0 : cumulative_starts_.back(); }
  const SamplerOptions& options() const { return options_; }
  const std::vector<Track>& tracks() const { return tracks_; }

  /// B windows (B even, > 0), each L x 136, normalised per window (then augmented if enabled);
  /// rows 2k and 2k+1 form a pair.
  std::vector<TrackMatrix> sample(int batch, Rng& rng) const;

 private:
  struct Start {
    std::size_t track;
    Eigen::Index row;
  };
  int raw_length() const { return window_length() + options_.smoothing - 1; }
  std::uint64_t starts_in(std::size_t track) const;
  Start draw_start(Rng& rng) const;
  Start draw_start_in(std::size_t track, Rng& rng) const;
  TrackMatrix make_window(const Start& start, Rng& rng) const;

  std::vector<Track> tracks_;
  SamplerOptions options_;
  std::vector<std::uint64_t> cumulative_starts_;  // [i] = starts in tracks 0..i
};

}  // namespace suhmo::data
