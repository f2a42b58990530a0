// A procedural talking-head dataset: 68-point landmark tracks of synthetic people, for tests,
// examples and smoke-training without real data.
//
// Each identity is a hand-made 3-D iBUG face template with random but plausible proportions and
// a motion temperament (calm ... animated). Each clip drives it with head rotation and
// translation at several time scales (smoothed Ornstein-Uhlenbeck sway plus occasional nods and turns),
// blinks, speech-like jaw and lip motion in bursts separated by pauses, and brow raises; then
// projects it with a perspective camera to pixels at 25 fps and adds tracker-like jitter.
// Output is fully determined by the seed, on every platform (see random.hpp).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "data/landmarks.hpp"

namespace suhmo::data {

struct SynthOptions {
  int clips = 24;
  int frames = 750;  // per clip (30 s at 25 fps)
  std::uint64_t seed = 1;
  double width = 512, height = 512;  // frame size in pixels
  int test_clips = -1;               // -1: 20 % of the clips (at least 1)
};

/// Throws std::invalid_argument with a message naming the bad option.
void validate(const SynthOptions& options);

/// Number of test clips options resolve to.
int resolved_test_clips(const SynthOptions& options);

/// The clips in memory, train clips first. Identities never span the two splits.
std::vector<Track> synthesise(const SynthOptions& options);

struct SynthSummary {
  int clips = 0, frames = 0;  // frames per clip
  int train_clips = 0, test_clips = 0;
  int train_identities = 0, test_identities = 0;
  double mean_iod = 0;           // pixels, over all frames
  double mean_speed_per_iod = 0; // mean over frames of (mean landmark speed / IOD), per frame
};

SynthSummary summarise(const std::vector<Track>& tracks);

/// Writes synthesise(options) to `dir` as train/<id>_<k>.npy, test/<id>_<k>.npy (float32
/// [T,68,2]) and manifest.csv (columns file,identity,fps,split,width,height,frames,...). Refuses
/// an existing non-empty `dir` unless `force` (then files of the same name are replaced, others
/// left alone). Every file is written atomically and the manifest last, so a folder with a
/// manifest is always complete.
SynthSummary write_synthetic_dataset(const std::string& dir, const SynthOptions& options, bool force = false);

}  // namespace suhmo::data
