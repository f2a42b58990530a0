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
#include "losses/gan_losses.hpp"
#include "models/discriminator.hpp"
#include "nn/checkpoint.hpp"
#include "nn/optim.hpp"

SUHMO_BEGIN
namespace models {

struct TrainConfig {
  int batch = 32;            ///< sequences per step (even: B/2 pairs)
  std::int64_t iters = 2000;
  double lr_g = 2e-4, lr_d = 1e-4;
  double beta1 = 0.5, beta2 = 0.999;
  std::int64_t lr_step = 0;  ///< StepLR step in iterations (0 = constant learning rates)
  double lr_gamma = 0.1;
  double clip = 1.0;         ///< global gradient-norm clip for G and D (code: 1.0; 0 = off)
  double lambda_l2 = 1e-2;   ///< paper lambda
  double lambda_rec = 0;     ///< reconstruction L2 on teacher-forced observed frames (code: 1e-3)
  /// Weight of the velocity moment-matching term (losses/velocity_moments.hpp; not in the paper,
  /// 0 = off): generated velocities' second moments along the principal directions of real ones
  /// are pulled to the data's (measured once, from training windows, at the start of the run).
  double lambda_speed = 0;
  /// The first warmup_iters G steps use the L2 term alone (D trains meanwhile): the generator
  /// first learns plausible average dynamics by regression, then the adversarial loss adds the
  /// motion. A pretraining schedule; 0 = the paper (adversarial from the start).
  std::int64_t warmup_iters = 0;
  /// Burn-in (not in the paper; 0 = off): in a share of the steps, G first free-runs
  /// 2..burn_in frames under NoGrad, and the discriminators judge the pred_len frames that
  /// follow, so G is trained on the far-from-reference states it drifts into when it generates
  /// hundreds of frames (training windows hold only ~45). Such steps have no L2 term: no real
  /// continuation exists that far out.
  int burn_in = 0;
  double burn_in_share = 0.5;
  /// Exponential moving average of G's weights (not in the paper; 0 = off), the GAN practice of
  /// ProGAN/BigGAN: after every G step, ema = ema_decay ema + (1 - ema_decay) w. The average is
  /// saved with the checkpoint and is what `generate` and `eval` use; training uses the raw G.
  double ema_decay = 0;
  /// Iterations between kept snapshots (RUNDIR/snapshots/ITER; 0 = none). GAN quality swings
  /// between checkpoints, so a run keeps snapshots to select from (scripts/select_snapshot.py).
  std::int64_t keep_every = 0;
  bool same_track_pairs = false;
  bool augment = true;
  bool centre_frames = false;  ///< VoxCeleb2-style per-frame centring instead of per-window normalisation
  int smoothing = 2;
  std::uint64_t seed = 1;

  std::string to_text() const;
  static TrainConfig parse(const std::string& text);
  void validate() const;
};

struct StepStats {
  std::int64_t iteration = 0;
  int observed = 0;
  int burn_in = 0;  ///< frames G free-ran before its graded frames in the G step
  double d_loss = 0, d_frame = 0, d_marginal = 0, d_joint = 0;
  double g_loss = 0, g_adversarial = 0, g_l2 = 0, g_reconstruction = 0, g_speed = 0;
  double g_grad_norm = 0, d_grad_norm = 0;
  bool finite() const;
};

class Trainer {
 public:
  Trainer(const ModelConfig& model, const TrainConfig& train, std::vector<Track> tracks);

  StepStats step();
  std::int64_t iteration() const { return iteration_; }
  const ModelConfig& model_config() const { return model_; }
  const TrainConfig& train_config() const { return train_; }
  Generator& generator() { return *generator_; }
  /// The weight average (TrainConfig::ema_decay), or the raw G when there is none.
  Generator& averaged_generator() { return ema_generator_ ? *ema_generator_ : *generator_; }
  Discriminators& discriminators() { return *discriminators_; }

  nn::Checkpoint checkpoint() const;
  /// Throws nn::CheckpointError when the checkpoint is not of this model.
  void restore(const nn::Checkpoint& checkpoint);

 private:
  struct RealBatch {
    std::vector<Var> positions;  // 2 history frames, `observed` observed frames, pred_len frames
    int observed;
  };
  RealBatch draw_batch();
  int draw_burn_in();
  std::vector<Var> fake_sequence(const RealBatch& real, const Rollout& r, int burn_in) const;
  std::optional<ad::ConstantOperandScope> weights_constant_until_update() const;
  double discriminator_step(StepStats& stats);
  void generator_step(StepStats& stats);

  ModelConfig model_;
  TrainConfig train_;
  nn::Rng rng_;
  std::unique_ptr<Generator> generator_, ema_generator_;
  std::unique_ptr<Discriminators> discriminators_;
  std::unique_ptr<nn::Adam> adam_g_, adam_d_;
  data::WindowSampler sampler_;
  data::Rng data_rng_;
  Mat speed_directions_, speed_moments_;  ///< (136, K), (1, K): the moment-matching term's; empty when it is off
  std::int64_t iteration_ = 0;
};

/// Model kind written into checkpoints.
inline constexpr const char* kCheckpointKind = "suhmo-gan";
/// The checkpoint store of G's weight average (TrainConfig::ema_decay), when the run keeps one.
inline constexpr const char* kAveragedGeneratorStore = "generator_ema";

}  // namespace models
SUHMO_END
