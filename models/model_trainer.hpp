// What `suhmo train` drives, whatever the model: a training run advanced one iteration at a time,
// checkpointed and restored bit-for-bit. SUHMo and its GAN ablations train with models::Trainer
// (models/trainer.hpp), the variational baselines with models::VaeTrainer
// (models/vae_trainer.hpp); make_trainer() picks by ModelConfig::variant. Also here: the
// training settings, the statistics of a step, and the pieces both trainers share.
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "data/preprocess.hpp"
#include "models/config.hpp"
#include "models/config_table.hpp"
#include "models/data_parallel.hpp"
#include "models/generator.hpp"
#include "nn/checkpoint.hpp"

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
  double g_loss = 0, g_adversarial = 0, g_l2 = 0, g_reconstruction = 0, g_speed = 0, g_travel = 0, g_spread = 0;
  double g_grad_norm = 0, d_grad_norm = 0;
  /// Sequences the discriminator augmentation transformed: real and generated in the D step,
  /// generated in the G step.
  int augmented_real = 0, augmented_fake = 0, augmented_g = 0;
  /// Variational models: g_loss = g_reconstruction + kl_weight * kl, with kl the KL term
  /// (models/vae_trainer.hpp).
  double kl = 0;
  bool finite() const;
};

class ModelTrainer {
 public:
  virtual ~ModelTrainer() = default;
  virtual StepStats step() = 0;
  virtual std::int64_t iteration() const = 0;
  virtual const ModelConfig& model_config() const = 0;
  virtual const TrainConfig& train_config() const = 0;
  /// The generator that generate/eval use: G's weight average when the run keeps one.
  virtual Generator& averaged_generator() = 0;
  virtual nn::Checkpoint checkpoint() const = 0;
  /// Throws nn::CheckpointError when the checkpoint is not of this model.
  virtual void restore(const nn::Checkpoint& checkpoint) = 0;
};

/// The trainer of `model.variant`: a VaeTrainer for actor and hitdvae, else a (GAN) Trainer, one
/// process of a data-parallel run with `parallel` (models::Trainer's constructor). The VAE
/// trainers train in one process: with `parallel` of more than one process they throw
/// std::invalid_argument.
std::unique_ptr<ModelTrainer> make_trainer(const ModelConfig& model, const TrainConfig& train, std::vector<Track> tracks,
                                           DataParallel* parallel = nullptr);

/// Model kind written into checkpoints (every variant: generate and eval load any of them).
inline constexpr const char* kCheckpointKind = "suhmo-gan";
/// The checkpoint's extra key holding the run's training configuration (TrainConfig::to_text()).
inline constexpr const char* kTrainConfigKey = "train_config";

/// The training windows of a run: 2 history frames, max_observed observed and pred_len frames.
data::SamplerOptions sampler_options(const ModelConfig& m, const TrainConfig& t);
/// Replaces a velocity_scale / acceleration_scale of 0 by the data's: the ratio of the positions'
/// spread to the velocities' (accelerations'), measured on a few batches of training windows.
void estimate_feature_scales(ModelConfig& m, const data::WindowSampler& sampler, std::uint64_t seed);
/// A random generator's state as text for a checkpoint record, and back (CheckpointError).
std::string rng_text(const std::mt19937_64& rng);
void rng_from_text(std::mt19937_64& rng, const std::string& text);
/// The iteration record of a checkpoint (CheckpointError when missing or malformed).
std::int64_t checkpoint_iteration_record(const nn::Checkpoint& c);
/// The record `key` of a checkpoint's extra records (CheckpointError when missing).
const std::string& checkpoint_record(const nn::Checkpoint& c, const char* key);
/// Throws CheckpointError unless `c` is a suhmo model checkpoint of the configuration `model`
/// (compared as parsed configurations: an older config_version has another text for the same model).
void check_checkpoint_model(const nn::Checkpoint& c, const ModelConfig& model);

}  // namespace models
SUHMO_END
