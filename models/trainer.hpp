// One SUHMo training run: the generator, the three discriminators, their Adam optimisers, the
// window sampler and the random state, advanced one iteration (one D step, then one G step, as
// the paper and the authors' code do) at a time. checkpoint()/restore() capture all of it, so a
// resumed run continues bit-for-bit (same seed and thread count).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "autograd/gemm.hpp"
#include "data/preprocess.hpp"
#include "losses/d_augment.hpp"
#include "losses/gan_losses.hpp"
#include "models/config_table.hpp"
#include "models/data_parallel.hpp"
#include "models/discriminator.hpp"
#include "nn/checkpoint.hpp"
#include "nn/optim.hpp"

SUHMO_BEGIN
namespace models {

/// How a run trains; the settings are the rows of models/train_settings.inc.
struct TrainConfig {
#define SUHMO_SETTING(type, name, default_value, range, on_resume, help) type name = default_value;
#include "models/train_settings.inc"
#undef SUHMO_SETTING

  /// key=value lines, as ModelConfig::to_text.
  std::string to_text() const;
  /// Throws std::invalid_argument on a malformed, missing or unknown key or a value out of range.
  static TrainConfig parse(const std::string& text);
  /// Throws SettingError naming the setting when a value is out of range.
  void validate() const;

  static const std::vector<Setting<TrainConfig>>& settings();
};

struct StepStats {
  std::int64_t iteration = 0;
  int observed = 0;
  int burn_in = 0;  ///< frames G free-ran before its graded frames in the G step
  double d_loss = 0, d_frame = 0, d_marginal = 0, d_joint = 0;
  double g_loss = 0, g_adversarial = 0, g_l2 = 0, g_reconstruction = 0, g_speed = 0;
  double g_grad_norm = 0, d_grad_norm = 0;
  /// Sequences the discriminator augmentation transformed: real and generated in the D step,
  /// generated in the G step.
  int augmented_real = 0, augmented_fake = 0, augmented_g = 0;
  bool finite() const;
};

/// The discriminators' mean scores on real windows (hinge: a D sure of its data scores >= 1).
struct RealScores {
  double frame = 0, marginal = 0, joint = 0;
};

class Trainer {
 public:
  /// With `parallel` (kept, not owned), this is one process of a data-parallel run: TrainConfig::
  /// batch is the global batch, this process trains on its share of the rows and averages the
  /// gradients (and the step's statistics) with the others; every process then holds the same
  /// model, equal within float32 summation error to a single process's on the whole batch.
  Trainer(const ModelConfig& model, const TrainConfig& train, std::vector<Track> tracks, DataParallel* parallel = nullptr);

  StepStats step();
  std::int64_t iteration() const { return iteration_; }
  const ModelConfig& model_config() const { return model_; }
  const TrainConfig& train_config() const { return train_; }
  Generator& generator() { return *generator_; }
  /// The weight average (TrainConfig::ema_decay), or the raw G when there is none.
  Generator& averaged_generator() { return ema_generator_ ? *ema_generator_ : *generator_; }
  Discriminators& discriminators() { return *discriminators_; }
  /// D's mean scores on `count` (even) real windows of `tracks`, drawn as training draws them
  /// with `seed` (training's random state is not touched), under NoGrad. On the training tracks
  /// against held-out ones, the gap is how far D has memorised its data. Clears the tape.
  RealScores real_scores(const std::vector<Track>& tracks, int count, std::uint64_t seed);
  /// The tracks G and D train on.
  const std::vector<Track>& training_tracks() const { return sampler_.tracks(); }

  nn::Checkpoint checkpoint() const;
  /// Throws nn::CheckpointError when the checkpoint is not of this model.
  void restore(const nn::Checkpoint& checkpoint);

 private:
  struct RealBatch {
    std::vector<Var> positions;  // 2 history frames, `observed` observed frames, pred_len frames
    int observed;
  };
  RealBatch draw_batch();
  /// The velocity G is given at the first observed frame (TrainConfig::start_at_rest).
  Var initial_velocity(const RealBatch& real) const;
  int draw_burn_in();
  std::vector<Var> fake_sequence(const RealBatch& real, const Rollout& r, int burn_in) const;
  std::optional<ad::ConstantOperandScope> weights_constant_until_update() const;
  double discriminator_step(StepStats& stats);
  void generator_step(StepStats& stats);
  void average_gradients(ad::ParamStore& store) const;
  void average_statistics(StepStats& stats) const;

  ModelConfig model_;
  TrainConfig train_;
  nn::Rng rng_;
  std::unique_ptr<Generator> generator_, ema_generator_;
  std::unique_ptr<Discriminators> discriminators_;
  std::unique_ptr<nn::Adam> adam_g_, adam_d_;
  data::WindowSampler sampler_;
  data::Rng data_rng_;
  losses::DiscriminatorAugment d_augment_;
  Mat speed_directions_, speed_moments_;  ///< (136, K), (1, K): the moment-matching term's; empty when it is off
  Mat offset_moments_;                    ///< (1, K): the batch-mean displacement term's unit; empty when it is off
  std::int64_t iteration_ = 0;
  DataParallel* parallel_ = nullptr;
  BatchShare share_;  ///< this process's rows of each batch
};

/// Model kind written into checkpoints.
inline constexpr const char* kCheckpointKind = "suhmo-gan";
/// The checkpoint store of G's weight average (TrainConfig::ema_decay), when the run keeps one.
inline constexpr const char* kAveragedGeneratorStore = "generator_ema";

}  // namespace models
SUHMO_END
