// Generation from a single reference pose (paper §3.3): the reference is paired with a
// transformed copy of itself (flip with left/right relabelling, rescale, translation) or with a
// given partner pose, and the pair is driven by the generator one frame at a time.
//
// FaceAnimator is the streaming API for programs that need motion in real time (a game's
// background characters): reset() with a reference pose, then next() per frame, in constant
// memory and O(1) (RNN) or O(t) (Transformer, KV cache) time per frame. `suhmo generate` uses it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "data/preprocess.hpp"
#include "models/generator.hpp"

SUHMO_BEGIN
namespace models {

/// A trained generator loaded from a run directory's checkpoint (generator weights only).
struct LoadedGenerator {
  ModelConfig config;
  std::unique_ptr<Generator> generator;
  bool averaged = false;  ///< the weights are the run's exponential moving average
};
/// `path` is a checkpoint file or a run directory holding checkpoint.bin. When the run kept a
/// weight average of G (train --ema-decay), that is the generator loaded.
LoadedGenerator load_generator(const std::string& path);

struct AnimatorOptions {
  int samples = 1;          ///< independent sequences from the same reference
  std::uint64_t seed = 1;   ///< drives the partner transforms
  bool random_initial_velocity = false;  ///< the authors' random v0 ~ U(-0.01, 0.01)^2 (global drift)
  data::AugmentOptions partner;          ///< how the partner copy is transformed
  /// The reference is normalised like a one-frame training window (its bounding square to the
  /// unit square), then scaled by this about the centre: a still face fills the square more than
  /// a moving one does in training windows (whose square also holds the motion) and augmentation
  /// shrinks training faces further, so 1.0 would put the reference at the edge of what G saw.
  double reference_scale = 0.7;
};

class FaceAnimator {
 public:
  FaceAnimator(Generator& generator, AnimatorOptions options = {});

  /// Starts from a reference pose in pixels (1 x 136). Each sample gets its own transformed copy
  /// of the reference as partner, or `partner` (1 x 136, pixels) when given.
  void reset(const Eigen::RowVectorXd& reference_pixels, const Eigen::RowVectorXd* partner_pixels = nullptr);
  /// The next frame of every sample, in the reference's pixel coordinates: samples x 136.
  TrackMatrix next();

  int samples() const { return options_.samples; }
  std::int64_t frames_generated() const { return frame_; }

 private:
  Generator& generator_;
  AnimatorOptions options_;
  data::Rng rng_;
  data::NormMap map_;  // pixels -> the unit square the model works in
  Mat x_, v_;          // current normalised positions and velocities of all 2*samples rows
  std::int64_t frame_ = 0;
};

/// Convenience: `frames` frames from one reference; returns samples x (frames+1) x 136 in
/// pixels, frame 0 being the reference.
std::vector<TrackMatrix> animate(Generator& generator, const Eigen::RowVectorXd& reference_pixels, int frames,
                                 const AnimatorOptions& options, const Eigen::RowVectorXd* partner_pixels = nullptr);

}  // namespace models
SUHMO_END
