#include "models/animator.hpp"

#include <algorithm>
#include <filesystem>

#include "autograd/ops.hpp"
#include "nn/checkpoint.hpp"
#include "models/trainer.hpp"

SUHMO_BEGIN
namespace models {

LoadedGenerator load_generator(const std::string& path) {
  std::string file = std::filesystem::is_directory(path) ? (std::filesystem::path(path) / "checkpoint.bin").string() : path;
  if (!std::filesystem::exists(file)) throw std::runtime_error(file + ": no checkpoint (train a model with 'suhmo train --out DIR' first)");
  nn::Checkpoint c = nn::load_checkpoint(file);
  if (c.kind != kCheckpointKind) throw nn::CheckpointError(file + ": not a SUHMo checkpoint (kind '" + c.kind + "')");
  LoadedGenerator g;
  try {
    g.config = ModelConfig::parse(c.config);
  } catch (const std::invalid_argument& e) {
    throw nn::CheckpointError(file + ": " + e.what());
  }
  nn::Rng rng(0);
  g.generator = make_generator(g.config, rng);
  // A run with a weight average generates with it (TrainConfig::ema_decay).
  const bool has_average = std::any_of(c.stores.begin(), c.stores.end(),
                                       [](const nn::StoreSnapshot& s) { return s.name == kAveragedGeneratorStore; });
  g.averaged = has_average;
  try {
    nn::restore_store(c.store(has_average ? kAveragedGeneratorStore : "generator"), g.generator->params());
  } catch (const nn::CheckpointError& e) {
    throw nn::CheckpointError(file + ": " + e.what());  // a shape that does not fit its own config
  }
  return g;
}

FaceAnimator::FaceAnimator(Generator& generator, AnimatorOptions options)
    : generator_(generator), options_(options), rng_(options.seed) {
  if (options_.samples < 1) throw std::invalid_argument("samples must be at least 1");
}

void FaceAnimator::reset(const Eigen::RowVectorXd& reference, const Eigen::RowVectorXd* partner) {
  if (reference.size() != kFrameDim || !reference.allFinite())
    throw std::invalid_argument("the reference pose must be 68 finite (x, y) points");
  // The model works in the unit square of a window; a one-frame window maps the reference there.
  data::NormalisedWindow ref = data::normalise(TrackMatrix(reference));
  const double k = options_.reference_scale;
  if (!(k > 0 && k <= 1)) throw std::invalid_argument("reference_scale must be in (0, 1]");
  ref.frames.array() = k * ref.frames.array() + 0.5 * (1 - k);  // scale about (0.5, 0.5)
  map_ = ref.maps[0];
  map_.scale *= k;
  map_.offset = k * map_.offset.array() + 0.5 * (1 - k);
  TrackMatrix partner_norm;
  if (partner != nullptr) {
    if (partner->size() != kFrameDim || !partner->allFinite()) throw std::invalid_argument("the partner pose must be 68 finite (x, y) points");
    partner_norm = data::normalise(TrackMatrix(*partner)).frames;
    partner_norm.array() = k * partner_norm.array() + 0.5 * (1 - k);
  }
  const int S = options_.samples;
  x_.resize(2 * S, kFrameDim);
  v_.setZero(2 * S, kFrameDim);
  for (int s = 0; s < S; ++s) {
    TrackMatrix p = partner != nullptr ? partner_norm : ref.frames;
    if (partner == nullptr) data::augment(p, rng_, options_.partner);
    x_.row(2 * s) = ref.frames.row(0).cast<Real>();
    x_.row(2 * s + 1) = p.row(0).cast<Real>();
    if (options_.random_initial_velocity)
      for (int m = 0; m < 2; ++m) {
        double vx = data::uniform(rng_, -0.01, 0.01), vy = data::uniform(rng_, -0.01, 0.01);
        for (int i = 0; i < kFrameDim; i += 2) v_(2 * s + m, i) = Real(vx), v_(2 * s + m, i + 1) = Real(vy);
      }
  }
  ad::NoGrad no_grad;
  ad::TapeScope scope;
  generator_.seed_noise(options_.seed);
  generator_.begin(ad::tape().constant(x_), ad::tape().constant(v_));
  generator_.keep_state_off_tape();
  frame_ = 0;
}

TrackMatrix FaceAnimator::next() {
  ad::NoGrad no_grad;
  ad::TapeScope scope;  // this frame's values are discarded on return: constant memory
  Mat next = generator_.step(ad::tape().constant(x_), ad::tape().constant(v_)).val();
  generator_.keep_state_off_tape();
  v_ = next - x_;
  x_ = next;
  ++frame_;
  TrackMatrix out(options_.samples, kFrameDim);
  for (int s = 0; s < options_.samples; ++s) out.row(s) = x_.row(2 * s).cast<double>();
  return data::denormalise(out, std::vector<data::NormMap>(static_cast<std::size_t>(options_.samples), map_));
}

std::vector<TrackMatrix> animate(Generator& generator, const Eigen::RowVectorXd& reference, int frames,
                                 const AnimatorOptions& options, const Eigen::RowVectorXd* partner) {
  FaceAnimator a(generator, options);
  a.reset(reference, partner);
  std::vector<TrackMatrix> out(static_cast<std::size_t>(options.samples), TrackMatrix(frames + 1, kFrameDim));
  for (auto& seq : out) seq.row(0) = reference;
  for (int t = 1; t <= frames; ++t) {
    TrackMatrix f = a.next();
    for (int s = 0; s < options.samples; ++s) out[static_cast<std::size_t>(s)].row(t) = f.row(s);
  }
  return out;
}

}  // namespace models
SUHMO_END
