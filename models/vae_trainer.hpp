// Training of the variational baselines (ACTOR, HiT-DVAE; models/variational.hpp): per
// iteration one Adam step on the negative ELBO of a batch of training windows,
//   loss = L2 + kl_weight * KL,
// with L2 the paper's reconstruction term (losses::feature_l2 over position, velocity and
// acceleration of the window's frames 1..pred_len, the same term SUHMo's generator gets) and KL
// the model's KL term. Windows are drawn as SUHMo's are (data::WindowSampler, one reference frame
// after the two history frames). The generator's learning rate, Adam betas, gradient clip and
// learning-rate schedule are the run's (lr_g, beta1, beta2, clip, lr_step); the GAN's own
// settings are refused (validate_for_vae). Checkpoints hold the model with its Adam state and
// both random generators, so a resumed run continues bit-for-bit.
#pragma once

#include <memory>
#include <vector>

#include "models/model_trainer.hpp"
#include "models/variational.hpp"
#include "nn/optim.hpp"

SUHMO_BEGIN
namespace models {

/// Throws SettingError naming the first GAN-only training setting that is not at its default
/// (discriminator learning rate excepted: it is unused).
void validate_for_vae(const TrainConfig& train);

class VaeTrainer final : public ModelTrainer {
 public:
  VaeTrainer(const ModelConfig& model, const TrainConfig& train, std::vector<Track> tracks);

  StepStats step() override;
  std::int64_t iteration() const override { return iteration_; }
  const ModelConfig& model_config() const override { return model_; }
  const TrainConfig& train_config() const override { return train_; }
  Generator& averaged_generator() override { return *model_net_; }
  VariationalGenerator& model() { return *model_net_; }
  nn::Checkpoint checkpoint() const override;
  void restore(const nn::Checkpoint& checkpoint) override;

  /// The reconstruction (L2) and KL of a batch of windows (2 history frames, the reference,
  /// pred_len frames, each (B,136)), on the tape: the loss of a step, for tests and step().
  /// Without `noise` (nullptr) the latents are the posterior means (VariationalGenerator::reconstruct).
  struct Loss {
    Var reconstruction, kl, total;
  };
  Loss loss(const std::vector<Var>& window, nn::Rng* noise);

 private:
  std::vector<Var> draw_batch();

  ModelConfig model_;
  TrainConfig train_;
  nn::Rng rng_;
  data::WindowSampler sampler_;
  data::Rng data_rng_;
  std::unique_ptr<VariationalGenerator> model_net_;
  std::unique_ptr<nn::Adam> adam_;
  std::int64_t iteration_ = 0;
};

}  // namespace models
SUHMO_END
