// The smallest model configuration the model tests train and check (every width a few units, a
// 4-frame prediction, so a gradient check or a few training steps take milliseconds), and the
// small synthetic dataset and training configuration they train with.
#pragma once

#include <vector>

#include "data/synth.hpp"
#include "models/config.hpp"
#include "models/model_trainer.hpp"

namespace suhmo::testing {

inline models::ModelConfig tiny_model_config(models::Variant v) {
  models::ModelConfig c;
  c.variant = v;
  c.hidden = 6;
  c.embed = 4;
  c.embed_d = 4;
  c.pred_len = 4;
  c.max_observed = 2;
  c.min_window = 2;
  c.spectral_norm_d = false;  // the power iteration moves u on every training forward
  return c;
}

/// Its training: batch 4 (two pairs), seed 9.
inline models::TrainConfig tiny_training_config() {
  models::TrainConfig t;
  t.batch = 4;
  t.seed = 9;
  return t;
}

/// Four synthetic clips of 120 frames (seed 3).
inline std::vector<Track> tiny_tracks() {
  data::SynthOptions o;
  o.clips = 4;
  o.frames = 120;
  o.seed = 3;
  return data::synthesise(o);
}

}  // namespace suhmo::testing
