#include "models/vae_trainer.hpp"

#include "autograd/gemm.hpp"
#include "autograd/ops.hpp"
#include "losses/gan_losses.hpp"
#include "models/discriminator.hpp"

SUHMO_BEGIN
namespace models {

void validate_for_vae(const TrainConfig& train) {
  const TrainConfig defaults;
  for (const char* key : {"lambda_l2", "lambda_rec", "lambda_speed", "lambda_offset", "lambda_travel", "lambda_spread", "warmup_iters", "burn_in", "start_at_rest", "ema_decay",
                          "d_augment", "d_augment_noise", "r1_gamma", "d_steps"}) {
    const Setting<TrainConfig>* s = find_setting(TrainConfig::settings(), key);
    if (s->get(train) != s->get(defaults))
      throw SettingError(key, "is a SUHMo (GAN) training setting; actor and hitdvae train without it (leave it at " + s->get(defaults) + ")");
  }
}

VaeTrainer::VaeTrainer(const ModelConfig& model, const TrainConfig& train, std::vector<Track> tracks)
    : model_(model),
      train_(train),
      rng_(train.seed),
      sampler_(std::move(tracks), sampler_options(model, train)),
      data_rng_(train.seed ^ 0x9E3779B97F4A7C15ULL) {
  if (!is_variational(model_.variant)) throw std::invalid_argument("VaeTrainer: the variant must be actor or hitdvae");
  estimate_feature_scales(model_, sampler_, train.seed + 1);
  model_.validate();
  train_.validate();
  validate_for_vae(train_);
  std::unique_ptr<Generator> g = make_generator(model_, rng_);
  model_net_.reset(static_cast<VariationalGenerator*>(g.release()));
  adam_ = std::make_unique<nn::Adam>(model_net_->params(), nn::AdamOptions{train.lr_g, train.beta1, train.beta2, 1e-8});
}

std::vector<Var> VaeTrainer::draw_batch() {
  // The sampler's windows hold 2 history + max_observed + pred_len frames; a VAE window is the
  // last 3 + pred_len of them: history, the reference frame and the frames to reconstruct.
  std::vector<TrackMatrix> windows = sampler_.sample(train_.batch, data_rng_);
  const int first = model_.max_observed - 1;
  std::vector<Var> positions;
  for (int t = 0; t < 3 + model_.pred_len; ++t) {
    MatMap x = ad::tape().new_value(train_.batch, kFrameDim);
    for (int b = 0; b < train_.batch; ++b) x.row(b) = windows[static_cast<std::size_t>(b)].row(first + t).cast<Real>();
    positions.push_back(ad::tape().constant(x));
  }
  return positions;
}

VaeTrainer::Loss VaeTrainer::loss(const std::vector<Var>& window, nn::Rng* noise) {
  VariationalGenerator::Reconstruction r = model_net_->reconstruct(window, noise);
  // Features of frames 1..L: the velocity of frame 1 is taken from the (real) reference frame.
  std::vector<Var> fake(window.begin() + 1, window.begin() + 3);
  fake.insert(fake.end(), r.frames.begin(), r.frames.end());
  std::vector<Var> real(window.begin() + 1, window.end());
  Var l2 = losses::feature_l2(sequence_features(fake), sequence_features(real));
  return {l2, r.kl, ad::add(l2, ad::scale(r.kl, static_cast<Real>(model_.kl_weight)))};
}

StepStats VaeTrainer::step() {
  if (train_.lr_step > 0) nn::StepLR(train_.lr_g, train_.lr_step, train_.lr_gamma).apply(*adam_, iteration_);
  StepStats stats;
  ad::tape().clear();
  {
    // A step's products reuse each weight's packed form; the scope ends before Adam writes them.
    ad::ConstantOperandScope constant_weights({model_net_->params().value_span()});
    std::vector<Var> window = draw_batch();
    model_net_->params().zero_grad();
    Loss l = loss(window, &rng_);
    ad::tape().backward(l.total);
    stats.g_loss = l.total.val()(0, 0);
    stats.g_reconstruction = l.reconstruction.val()(0, 0);
    stats.kl = l.kl.val()(0, 0);
  }
  stats.g_grad_norm = train_.clip > 0 ? nn::clip_grad_norm(model_net_->params(), train_.clip) : nn::global_grad_norm(model_net_->params());
  adam_->step();
  ad::tape().clear();
  stats.observed = 1;
  stats.iteration = ++iteration_;
  return stats;
}

nn::Checkpoint VaeTrainer::checkpoint() const {
  nn::Checkpoint c;
  c.kind = kCheckpointKind;
  c.config = model_.to_text();
  c.stores.push_back(nn::snapshot_store("generator", model_net_->params(), adam_.get()));
  c.extra[kTrainConfigKey] = train_.to_text();
  c.extra["iteration"] = std::to_string(iteration_);
  c.extra["rng"] = rng_text(rng_);
  c.extra["data_rng"] = rng_text(data_rng_);
  return c;
}

void VaeTrainer::restore(const nn::Checkpoint& c) {
  check_checkpoint_model(c, model_);
  nn::Rng rng, data_rng;
  rng_from_text(rng, checkpoint_record(c, "rng"));
  rng_from_text(data_rng, checkpoint_record(c, "data_rng"));
  const std::int64_t iteration = checkpoint_iteration_record(c);
  nn::restore_store(c.store("generator"), model_net_->params(), adam_.get());
  rng_ = rng;
  data_rng_ = data_rng;
  iteration_ = iteration;
}

}  // namespace models
SUHMO_END
