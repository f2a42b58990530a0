// One SUHMo (GAN) training run: the generator, the three discriminators, their Adam optimisers, the
// window sampler and the random state, advanced one iteration (TrainConfig::d_steps D steps, one
// as in the paper and the authors' code, then one G step) at a time. checkpoint()/restore() capture
// all of it, so a resumed run continues bit-for-bit (same seed and thread count).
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
#include "models/model_trainer.hpp"
#include "nn/checkpoint.hpp"
#include "nn/optim.hpp"

SUHMO_BEGIN
namespace models {

/// The rules between the model's and the GAN training's settings (the trainer checks them too):
/// throws SettingError naming the setting.
void validate_for_gan(const ModelConfig& model, const TrainConfig& train);

/// The discriminators' mean scores on real windows (hinge: a D sure of its data scores >= 1).
struct RealScores {
  double frame = 0, marginal = 0, joint = 0;
};

class Trainer final : public ModelTrainer {
 public:
  /// With `parallel` (kept, not owned), this is one process of a data-parallel run: TrainConfig::
  /// batch is the global batch, this process trains on its share of the rows and averages the
  /// gradients (and the step's statistics) with the others; every process then holds the same
  /// model, equal within float32 summation error to a single process's on the whole batch.
  Trainer(const ModelConfig& model, const TrainConfig& train, std::vector<Track> tracks, DataParallel* parallel = nullptr);

  StepStats step() override;
  std::int64_t iteration() const override { return iteration_; }
  const ModelConfig& model_config() const override { return model_; }
  const TrainConfig& train_config() const override { return train_; }
  Generator& generator() { return *generator_; }
  /// The weight average (TrainConfig::ema_decay), or the raw G when there is none.
  Generator& averaged_generator() override { return ema_generator_ ? *ema_generator_ : *generator_; }
  Discriminators& discriminators() { return *discriminators_; }
  /// D's mean scores on `count` (even) real windows of `tracks`, drawn as training draws them
  /// with `seed` (training's random state is not touched), under NoGrad. On the training tracks
  /// against held-out ones, the gap is how far D has memorised its data. Clears the tape.
  RealScores real_scores(const std::vector<Track>& tracks, int count, std::uint64_t seed);
  /// The tracks G and D train on.
  const std::vector<Track>& training_tracks() const { return sampler_.tracks(); }

  nn::Checkpoint checkpoint() const override;
  /// Throws nn::CheckpointError when the checkpoint is not of this model.
  void restore(const nn::Checkpoint& checkpoint) override;

 private:
  struct RealBatch {
    std::vector<Var> positions;  // 2 history frames, `observed` observed frames, pred_len frames
    int observed;
  };
  RealBatch draw_batch();
  enum class NoiseDraw { DiscriminatorStep, GeneratorStep, SecondRollout };
  /// Seeds G's per-step noise input for this iteration's D step, G step, or the G step's second
  /// rollout (TrainConfig::lambda_spread).
  void seed_generator_noise(NoiseDraw draw);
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
  Mat offset_moments_;                    ///< (1, K): the batch-mean displacement and spread terms' unit; empty when both are off
  Mat travel_moments_;                    ///< (1, K): the travel term's target; empty when it is off
  std::int64_t iteration_ = 0;
  DataParallel* parallel_ = nullptr;
  BatchShare share_;  ///< this process's rows of each batch
};

/// The checkpoint store of G's weight average (TrainConfig::ema_decay), when the run keeps one.
inline constexpr const char* kAveragedGeneratorStore = "generator_ema";

}  // namespace models
SUHMO_END
