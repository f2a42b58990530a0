#include "models/model_trainer.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "models/trainer.hpp"
#include "models/vae_trainer.hpp"

SUHMO_BEGIN
namespace models {

// ---------------------------------------------------------------------------------------------
// TrainConfig
// ---------------------------------------------------------------------------------------------
const std::vector<Setting<TrainConfig>>& TrainConfig::settings() {
  static const std::vector<Setting<TrainConfig>> table{
#define SUHMO_SETTING(type, name, default_value, range, on_resume, help) \
  make_setting(#name, &TrainConfig::name, range, OnResume::on_resume, help),
#include "models/train_settings.inc"
#undef SUHMO_SETTING
  };
  return table;
}

namespace {
/// The rules between settings; each row's own range is in models/train_settings.inc.
const std::vector<SettingRule<TrainConfig>>& train_rules() {
  static const std::vector<SettingRule<TrainConfig>> rules{
      {"batch", "must be even (B/2 pairs of sequences)", [](const TrainConfig& c) { return c.batch % 2 == 0; }},
      {"burn_in", "must be 0 (off) or at least 2 frames", [](const TrainConfig& c) { return c.burn_in == 0 || c.burn_in >= 2; }},
  };
  return rules;
}
}  // namespace

std::string TrainConfig::to_text() const { return config_to_text(settings(), *this); }

TrainConfig TrainConfig::parse(const std::string& text) {
  TrainConfig c = config_from_text(settings(), text, ConfigKind::Train, "train config");
  c.validate();
  return c;
}

void TrainConfig::validate() const { check_config(settings(), train_rules(), *this); }

bool StepStats::finite() const {
  for (double v : {d_loss, g_loss, g_adversarial, g_l2, g_reconstruction, g_speed, g_travel, g_spread, g_grad_norm, d_grad_norm, kl})
    if (!std::isfinite(v)) return false;
  return true;
}

// ---------------------------------------------------------------------------------------------
// Shared by the trainers
// ---------------------------------------------------------------------------------------------
data::SamplerOptions sampler_options(const ModelConfig& m, const TrainConfig& t) {
  data::SamplerOptions o;
  o.obs_len = 2 + m.max_observed;  // two history frames define the first frame's derivatives
  o.pred_len = m.pred_len;
  o.smoothing = t.smoothing;
  o.normalisation = t.centre_frames ? data::Normalisation::kPerFrameCentred : data::Normalisation::kWindow;
  o.pairs = t.same_track_pairs ? data::PairMode::kSameTrack : data::PairMode::kRandom;
  o.augment = t.augment;
  return o;
}

std::string rng_text(const std::mt19937_64& rng) {
  std::ostringstream o;
  o << rng;
  return o.str();
}
void rng_from_text(std::mt19937_64& rng, const std::string& text) {
  std::istringstream in(text);
  in >> rng;
  if (!in) throw nn::CheckpointError("checkpoint: corrupt random-generator state");
}

/// Velocity and acceleration scales giving both the positions' spread in the D input (see
/// ModelConfig::velocity_scale), measured on a few batches of training windows.
void estimate_feature_scales(ModelConfig& m, const data::WindowSampler& sampler, std::uint64_t seed) {
  data::Rng rng(seed);
  double pos = 0, vel = 0, acc = 0;
  long count = 0;
  for (int batch = 0; batch < 8; ++batch)
    for (const TrackMatrix& w : sampler.sample(32, rng)) {
      TrackMatrix k = data::kinematics(w);
      for (Eigen::Index t = 2; t < k.rows(); ++t, ++count) {
        pos += (k.row(t).head(kFrameDim).array() - k.row(t).head(kFrameDim).mean()).square().mean();
        vel += k.row(t).segment(kFrameDim, kFrameDim).array().square().mean();
        acc += k.row(t).tail(kFrameDim).array().square().mean();
      }
    }
  auto ratio = [&](double x) { return x > 0 ? std::sqrt(pos / x) : 1.0; };
  if (m.velocity_scale == 0) m.velocity_scale = std::max(1.0, std::round(ratio(vel)));
  if (m.acceleration_scale == 0) m.acceleration_scale = std::max(1.0, std::round(ratio(acc)));
}

const std::string& checkpoint_record(const nn::Checkpoint& c, const char* key) {
  auto it = c.extra.find(key);
  if (it == c.extra.end()) throw nn::CheckpointError(std::string("checkpoint has no '") + key + "' record");
  return it->second;
}

void check_checkpoint_model(const nn::Checkpoint& c, const ModelConfig& model) {
  if (c.kind != kCheckpointKind) throw nn::CheckpointError("checkpoint is a '" + c.kind + "', not a SUHMo model");
  std::string config;
  try {
    config = ModelConfig::parse(c.config).to_text();
  } catch (const std::invalid_argument& e) {
    throw nn::CheckpointError(std::string("checkpoint: ") + e.what());
  }
  if (config != model.to_text())
    throw nn::CheckpointError("checkpoint was written by a model with another configuration:\n" + c.config);
}

std::int64_t checkpoint_iteration_record(const nn::Checkpoint& c) {
  const std::string& text = checkpoint_record(c, "iteration");
  std::int64_t iteration = -1;
  try {
    std::size_t used = 0;
    iteration = std::stoll(text, &used);
    if (used != text.size()) iteration = -1;
  } catch (const std::logic_error&) {
  }
  if (iteration < 0) throw nn::CheckpointError("checkpoint: corrupt iteration record '" + text + "'");
  return iteration;
}

std::unique_ptr<ModelTrainer> make_trainer(const ModelConfig& model, const TrainConfig& train, std::vector<Track> tracks,
                                           DataParallel* parallel) {
  if (is_variational(model.variant)) {
    // One process of one is a single-process run; the VAE trainer has no gradient averaging.
    if (parallel && parallel->size() > 1)
      throw std::invalid_argument(std::string("variant ") + to_string(model.variant) + " trains in one process only (data-parallel "
                                  "training is SUHMo's), not on " + std::to_string(parallel->size()) + " processes");
    return std::make_unique<VaeTrainer>(model, train, std::move(tracks));
  }
  return std::make_unique<Trainer>(model, train, std::move(tracks), parallel);
}

}  // namespace models
SUHMO_END
