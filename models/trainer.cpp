#include "models/trainer.hpp"

#include <algorithm>
#include <cmath>
#include <Eigen/Eigenvalues>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "autograd/gemm.hpp"
#include "autograd/ops.hpp"
#include "losses/gradient_penalty.hpp"
#include "losses/velocity_moments.hpp"
#include "models/shape_model.hpp"

SUHMO_BEGIN
namespace models {

// ---------------------------------------------------------------------------------------------
// Trainer
// ---------------------------------------------------------------------------------------------
namespace {
/// The principal directions of real per-frame velocities: the leading eigenvectors of their
/// second moment (136, K), from a few batches of training windows, and the second moment along
/// each (1, K): G's velocity modes (ModelConfig::velocity_modes) and the moment-matching target.
struct VelocityStatistics {
  Mat directions;
  Mat moments;
};
VelocityStatistics velocity_statistics(int modes, const data::WindowSampler& sampler, std::uint64_t seed) {
  data::Rng rng(seed);
  Eigen::MatrixXd moment = Eigen::MatrixXd::Zero(kFrameDim, kFrameDim);
  double count = 0;
  for (int batch = 0; batch < 8; ++batch)
    for (const TrackMatrix& w : sampler.sample(32, rng)) {
      TrackMatrix k = data::kinematics(w);
      for (Eigen::Index t = 2; t < k.rows(); ++t) {
        const Eigen::VectorXd v = k.row(t).segment(kFrameDim, kFrameDim).transpose();
        moment.noalias() += v * v.transpose();
        count += 1;
      }
    }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(moment);  // eigenvalues ascending
  // The second moment along an eigenvector is its eigenvalue (of the mean, not the sum).
  return {eig.eigenvectors().rightCols(modes).rowwise().reverse().cast<Real>(),
          (eig.eigenvalues().tail(modes).reverse().transpose() / count).cast<Real>()};
}

/// The mean square along each of `directions` (136, K) of the differences x_t − x_{earlier(t)} of
/// training windows, for every t >= first.
template <class Earlier>
Mat difference_moments(const Mat& directions, const data::WindowSampler& sampler, std::uint64_t seed, Eigen::Index first,
                       Earlier earlier) {
  data::Rng rng(seed);
  Eigen::RowVectorXd sum = Eigen::RowVectorXd::Zero(directions.cols());
  double count = 0;
  const Eigen::MatrixXd p = directions.cast<double>();
  for (int batch = 0; batch < 8; ++batch)
    for (const TrackMatrix& w : sampler.sample(32, rng))
      for (Eigen::Index t = first; t < w.rows(); ++t) {
        sum += ((w.row(t) - w.row(earlier(t))) * p).array().square().matrix();
        count += 1;
      }
  return (sum / count).cwiseMax(1e-12).cast<Real>();
}

/// Displacements over `lag` frames, x_{t+lag} − x_t: the travel term's target.
Mat lagged_moments(const Mat& directions, const data::WindowSampler& sampler, std::uint64_t seed, int lag) {
  return difference_moments(directions, sampler, seed, lag, [lag](Eigen::Index t) { return t - lag; });
}

/// Displacements x_t − x_0, over every frame after the first: the batch-mean displacement term's unit.
Mat displacement_moments(const Mat& directions, const data::WindowSampler& sampler, std::uint64_t seed) {
  return difference_moments(directions, sampler, seed, 1, [](Eigen::Index) { return Eigen::Index{0}; });
}

}  // namespace

void validate_for_gan(const ModelConfig& model, const TrainConfig& train) {
  if (train.lambda_travel > 0 && train.travel_lag > model.pred_len)
    throw SettingError("travel_lag", "must be at most pred_len (" + std::to_string(model.pred_len) + ") with lambda_travel > 0");
  if (train.lambda_spread > 0 && model.noise_dim == 0)
    throw SettingError("lambda_spread", "needs noise_dim > 0: without noise two rollouts of one start are the same");
  if (train.d_steps > 1 && !model.adversarial)
    throw SettingError("d_steps", "needs the discriminators (adversarial): the L2-only baseline has none to step");
}

Trainer::Trainer(const ModelConfig& model, const TrainConfig& train, std::vector<Track> tracks, DataParallel* parallel)
    : model_(model),
      train_(train),
      rng_(train.seed),
      sampler_(std::move(tracks), sampler_options(model, train)),
      data_rng_(train.seed ^ 0x9E3779B97F4A7C15ULL) {
  estimate_feature_scales(model_, sampler_, train.seed + 1);
  model_.validate();
  train_.validate();
  validate_for_gan(model_, train_);
  parallel_ = parallel;
  share_ = parallel_ ? batch_share(train_.batch, parallel_->rank(), parallel_->size()) : BatchShare{0, train_.batch};
  generator_ = make_generator(model_, rng_);
  if (model_.output_space == OutputSpace::PoseExpression) {
    // Measured once on the training tracks (not windows: a track's own mean shape needs the
    // whole track), stored with G.
    std::vector<TrackMatrix> frames;
    for (const Track& t : sampler_.tracks()) frames.push_back(t.frames);
    const ShapeModel shapes = estimate_shape_model(frames, model_.expression_modes);
    Mat spread(1, 2);
    spread << Real(shapes.log_scale_spread), Real(shapes.angle_spread);
    generator_->set_shape_model(shapes.mean_shape.cast<Real>(), shapes.basis.cast<Real>(), spread);
    if (model_.expected_shape_reversion) generator_->set_expression_share(expression_share(shapes).cast<Real>());
    if (model_.expression_range > 0)
      generator_->set_expression_range(coefficient_range(frames, shapes, model_.expression_range).cast<Real>());
    if (model_.scaled_steps) {
      data::Rng rng(train.seed + 3);
      std::vector<TrackMatrix> windows;
      for (int batch = 0; batch < 8; ++batch)
        for (TrackMatrix& w : sampler_.sample(32, rng)) windows.push_back(std::move(w));
      generator_->set_step_spread(pose_expression_step_spread(windows, shapes.mean_shape, shapes.basis).cast<Real>());
    }
  }
  d_augment_.probability = train_.d_augment;
  d_augment_.noise = train_.d_augment_noise;
  // G's velocity modes and the moment-matching term use the same directions (same windows), or
  // 24 of them without modes; measured once.
  // The batch-mean displacement term uses them too, with the windows' displacement moments.
  // The continuation spread term's target is the same displacement moments.
  const bool moment_terms = train_.lambda_speed > 0 || train_.lambda_offset > 0 || train_.lambda_travel > 0 || train_.lambda_spread > 0;
  if (model_.velocity_modes > 0 || moment_terms) {
    VelocityStatistics s = velocity_statistics(model_.velocity_modes > 0 ? model_.velocity_modes : 24, sampler_, train.seed + 2);
    if (model_.velocity_modes > 0) generator_->set_velocity_basis(s.directions);
    if (train_.lambda_offset > 0 || train_.lambda_spread > 0) offset_moments_ = displacement_moments(s.directions, sampler_, train.seed + 2);
    if (train_.lambda_travel > 0) travel_moments_ = lagged_moments(s.directions, sampler_, train.seed + 2, train_.travel_lag);
    if (moment_terms) {
      speed_directions_ = std::move(s.directions);
      speed_moments_ = std::move(s.moments);
    }
  }
  if (train_.ema_decay > 0) {
    nn::Rng unused(0);  // its initial weights are overwritten: rng_ must not move
    ema_generator_ = make_generator(model_, unused);
    std::copy(generator_->params().values(), generator_->params().values() + generator_->params().size(),
              ema_generator_->params().values());
  }
  discriminators_ = std::make_unique<Discriminators>(model_, rng_);
  adam_g_ = std::make_unique<nn::Adam>(generator_->params(), nn::AdamOptions{train.lr_g, train.beta1, train.beta2, 1e-8});
  adam_d_ = std::make_unique<nn::Adam>(discriminators_->params(), nn::AdamOptions{train.lr_d, train.beta1, train.beta2, 1e-8});
}

Trainer::RealBatch Trainer::draw_batch() {
  // Windows hold 2 history + max_observed + pred_len frames; this step observes k of them, so
  // its sequence starts max_observed - k frames in (the paper: "up to 5 observed frames").
  // Every process draws the whole batch (the same random stream) and keeps its share of the rows.
  std::vector<TrackMatrix> windows = sampler_.sample(train_.batch, data_rng_);
  const int k = 1 + static_cast<int>(data::uniform_index(data_rng_, static_cast<std::uint64_t>(model_.max_observed)));
  const int first = model_.max_observed - k;
  const int frames = 2 + k + model_.pred_len;
  RealBatch batch{{}, k};
  for (int t = 0; t < frames; ++t) {
    MatMap x = ad::tape().new_value(share_.rows, kFrameDim);
    for (int b = 0; b < share_.rows; ++b) x.row(b) = windows[share_.first + b].row(first + t).cast<Real>();
    batch.positions.push_back(ad::tape().constant(x));
  }
  return batch;
}

Var Trainer::initial_velocity(const RealBatch& real) const {
  if (!train_.start_at_rest) return ad::sub(real.positions[2], real.positions[1]);
  MatMap zero = ad::tape().new_value(real.positions[2].rows(), kFrameDim);  // this process's share of the batch
  zero.setZero();
  return ad::tape().constant(zero);
}

void Trainer::seed_generator_noise(NoiseDraw draw) {
  // A function of the seed, the iteration and the step: a resumed run draws the same noise, and
  // every process of a data-parallel run draws the whole batch's. The spread term's second
  // rollout draws from a stream of its own.
  std::uint64_t seed = (train_.seed + 1) * 0x9E3779B97F4A7C15ULL ^
                       (static_cast<std::uint64_t>(iteration_) * 2 + (draw == NoiseDraw::DiscriminatorStep ? 0 : 1));
  if (draw == NoiseDraw::SecondRollout) seed = (seed ^ 0xD1B54A32D192ED03ULL) * 0xBF58476D1CE4E5B9ULL;
  generator_->seed_step_noise(seed, share_.first, train_.batch);
}

int Trainer::draw_burn_in() {
  if (train_.burn_in == 0 || !data::bernoulli(data_rng_, train_.burn_in_share)) return 0;
  return 2 + static_cast<int>(data::uniform_index(data_rng_, static_cast<std::uint64_t>(train_.burn_in - 1)));
}

std::vector<Var> Trainer::fake_sequence(const RealBatch& real, const Rollout& r, int burn_in) const {
  // Aligned frame for frame with the real window: 2 history + k context + pred_len frames. The
  // history and context are the real frames, or after a burn-in the generated frames before the
  // graded ones (burn_in >= 2, so there are enough of them).
  if (burn_in == 0) {
    std::vector<Var> fake(real.positions.begin(), real.positions.begin() + 2);
    fake.insert(fake.end(), r.positions.begin(), r.positions.end());
    return fake;
  }
  const std::size_t length = real.positions.size();
  return std::vector<Var>(r.positions.end() - static_cast<std::ptrdiff_t>(length), r.positions.end());
}

std::optional<ad::ConstantOperandScope> Trainer::weights_constant_until_update() const {
  // A step's products reuse each weight's packed form (G's 40 steps pack a weight once, not 40
  // times); the scope must end before the optimiser writes the weights.
  return std::optional<ad::ConstantOperandScope>(std::in_place,
                                                 {generator_->params().value_span(), discriminators_->params().value_span()});
}

double Trainer::discriminator_step(StepStats& stats) {
  ad::tape().clear();
  std::optional<ad::ConstantOperandScope> constant_weights = weights_constant_until_update();
  RealBatch real = draw_batch();
  const int k = real.observed;
  const int burn_in = draw_burn_in();
  std::vector<Var> observed(real.positions.begin() + 2, real.positions.begin() + 2 + k);
  std::vector<Var> fake_positions;
  {
    ad::NoGrad no_grad;  // the D step does not differentiate through G
    seed_generator_noise(NoiseDraw::DiscriminatorStep);
    Rollout r = rollout(*generator_, observed, initial_velocity(real), model_.pred_len, burn_in);
    fake_positions = fake_sequence(real, r, burn_in);
  }
  const losses::BatchRows rows{share_.first, train_.batch};
  losses::Augmented real_seen = losses::augment_for_discriminators(real.positions, d_augment_, data_rng_, rows);
  losses::Augmented fake_seen = losses::augment_for_discriminators(fake_positions, d_augment_, data_rng_, rows);
  stats.augmented_real = real_seen.transformed;
  stats.augmented_fake = fake_seen.transformed;
  std::vector<Var> real_features = sequence_features(real_seen.positions);
  std::vector<Var> fake_features = sequence_features(fake_seen.positions);
  std::vector<Window> windows = draw_windows(model_, static_cast<int>(real_features.size()), rng_);
  discriminators_->params().zero_grad();
  ad::ParamStore& d_params = discriminators_->params();
  // Every training forward moves the spectral-norm power-iteration vectors (stored with D's
  // values), so the R1 estimate's perturbed forward must start from the values the real one saw:
  // otherwise the score difference over the tiny step would measure the change of sigma too.
  std::vector<Real> d_values_before_real;
  if (train_.r1_gamma > 0) d_values_before_real.assign(d_params.values(), d_params.values() + d_params.size());
  Scores sr = discriminators_->score(real_features, k, windows);
  Scores sf = discriminators_->score(fake_features, k, windows);
  Var loss = losses::discriminator_hinge(sr, sf);
  if (train_.r1_gamma > 0) {
    // On the inputs D saw (augmented or not), through the same windows.
    const std::vector<Real> d_values_now(d_params.values(), d_params.values() + d_params.size());
    std::copy(d_values_before_real.begin(), d_values_before_real.end(), d_params.values());
    Scores sp = discriminators_->score(losses::perturbed_inputs(real_features, train_.r1_step, data_rng_), k, windows);
    std::copy(d_values_now.begin(), d_values_now.end(), d_params.values());
    // d_loss then exceeds d_frame + d_marginal + d_joint by the penalty.
    loss = ad::add(loss, losses::finite_difference_r1(sr, sp, train_.r1_step, train_.r1_gamma));
  }
  auto hinge = [](Var r, Var f) { return ad::add(ad::hinge_real(r), ad::hinge_fake(f)).val()(0, 0); };
  stats.d_frame = hinge(sr.frame, sf.frame);
  stats.d_marginal = hinge(sr.marginal, sf.marginal);
  stats.d_joint = hinge(sr.joint, sf.joint);
  ad::tape().backward(loss);
  constant_weights.reset();
  average_gradients(discriminators_->params());
  stats.d_grad_norm = train_.clip > 0 ? nn::clip_grad_norm(discriminators_->params(), train_.clip)
                                      : nn::global_grad_norm(discriminators_->params());
  adam_d_->step();
  stats.d_loss = loss.val()(0, 0);
  ad::tape().clear();
  return stats.d_loss;
}

void Trainer::generator_step(StepStats& stats) {
  ad::tape().clear();
  std::optional<ad::ConstantOperandScope> constant_weights = weights_constant_until_update();
  RealBatch real = draw_batch();
  const int k = real.observed;
  stats.observed = k;
  // No burn-in while G learns by regression alone: the L2 term needs the real continuation.
  const bool adversarial = model_.adversarial && iteration_ >= train_.warmup_iters;
  const int burn_in = adversarial ? draw_burn_in() : 0;
  stats.burn_in = burn_in;
  std::vector<Var> observed(real.positions.begin() + 2, real.positions.begin() + 2 + k);
  generator_->params().zero_grad();
  seed_generator_noise(NoiseDraw::GeneratorStep);
  Rollout r = rollout(*generator_, observed, initial_velocity(real), model_.pred_len, burn_in);
  const std::vector<Var> fake_positions = fake_sequence(real, r, burn_in);
  std::vector<Var> fake_features = sequence_features(fake_positions);

  MatMap zero = ad::tape().new_value(1, 1);
  zero.setZero();
  Var loss = ad::tape().constant(zero);
  if (burn_in == 0) {
    std::vector<Var> real_features = sequence_features(real.positions);
    std::vector<Var> fake_generated(fake_features.begin() + k, fake_features.end());
    std::vector<Var> real_generated(real_features.begin() + k, real_features.end());
    Var l2 = losses::feature_l2(fake_generated, real_generated);
    loss = ad::scale(l2, static_cast<Real>(train_.lambda_l2));
    stats.g_l2 = l2.val()(0, 0);
  }
  if (adversarial) {
    discriminators_->params().set_requires_grad(false);  // D is frozen: no weight-gradient work
    std::vector<Window> windows = draw_windows(model_, static_cast<int>(fake_features.size()), rng_);
    // D judges what it was trained on: augmented sequences (G's gradient passes through the transform).
    std::vector<Var> judged = fake_features;
    if (d_augment_.probability > 0) {
      losses::Augmented seen =
          losses::augment_for_discriminators(fake_positions, d_augment_, data_rng_, {share_.first, train_.batch});
      stats.augmented_g = seen.transformed;
      judged = sequence_features(seen.positions);
    }
    Var adv = losses::generator_adversarial(discriminators_->score(judged, k, windows));
    discriminators_->params().set_requires_grad(true);
    stats.g_adversarial = adv.val()(0, 0);
    loss = ad::add(loss, adv);
  }
  // The batch statistics of the moment terms are of every process's rows.
  ad::ProcessMean across_processes;
  if (parallel_) across_processes = [this](Real* values, std::size_t count) { parallel_->average(values, count); };
  // The velocity and travel terms see the graded frames and the frame before them.
  const std::vector<Var> graded(fake_positions.end() - model_.pred_len - 1, fake_positions.end());
  if (train_.lambda_speed > 0) {
    Var speed = losses::velocity_moment_matching(losses::stacked_velocities(graded), speed_directions_, speed_moments_, across_processes);
    stats.g_speed = speed.val()(0, 0);
    loss = ad::add(loss, ad::scale(speed, static_cast<Real>(train_.lambda_speed)));
  }
  if (train_.lambda_travel > 0) {
    Var travel = losses::velocity_moment_matching(losses::stacked_displacements(graded, train_.travel_lag), speed_directions_,
                                                  travel_moments_, across_processes);
    stats.g_travel = travel.val()(0, 0);
    loss = ad::add(loss, ad::scale(travel, static_cast<Real>(train_.lambda_travel)));
  }
  if (train_.lambda_spread > 0) {
    // A second rollout of the same start (and burn-in) with other noise; the two are compared on
    // their graded frames.
    seed_generator_noise(NoiseDraw::SecondRollout);
    const Rollout other = rollout(*generator_, observed, initial_velocity(real), model_.pred_len, burn_in);
    std::vector<Var> differences;
    for (std::size_t t = other.positions.size() - static_cast<std::size_t>(model_.pred_len); t < other.positions.size(); ++t)
      differences.push_back(ad::sub(r.positions[t], other.positions[t]));
    Var spread = losses::continuation_spread_shortfall(ad::concat_rows(differences), speed_directions_, offset_moments_, across_processes);
    stats.g_spread = spread.val()(0, 0);
    loss = ad::add(loss, ad::scale(spread, static_cast<Real>(train_.lambda_spread)));
  }
  if (train_.lambda_offset > 0) {
    // The graded frames' displacements from the frame G started from (after a burn-in, hundreds
    // of frames back: where a common offset has built up).
    std::vector<Var> displacements;
    for (std::size_t t = fake_positions.size() - static_cast<std::size_t>(model_.pred_len); t < fake_positions.size(); ++t)
      displacements.push_back(ad::sub(fake_positions[t], r.positions.front()));
    Var offset = losses::displacement_mean_matching(ad::concat_rows(displacements), speed_directions_, offset_moments_, across_processes);
    loss = ad::add(loss, ad::scale(offset, static_cast<Real>(train_.lambda_offset)));
  }
  if (train_.lambda_rec > 0 && !r.reconstruction.empty()) {
    std::vector<Var> target(observed.begin() + 1, observed.end());
    Var rec = ad::scale(ad::mse(ad::concat_rows(r.reconstruction), ad::concat_rows(target)), Real(2));
    stats.g_reconstruction = rec.val()(0, 0);
    loss = ad::add(loss, ad::scale(rec, static_cast<Real>(train_.lambda_rec)));
  }
  ad::tape().backward(loss);
  constant_weights.reset();
  average_gradients(generator_->params());
  stats.g_grad_norm = train_.clip > 0 ? nn::clip_grad_norm(generator_->params(), train_.clip)
                                      : nn::global_grad_norm(generator_->params());
  adam_g_->step();
  if (ema_generator_) {
    const auto decay = static_cast<Real>(train_.ema_decay);
    const Real* w = generator_->params().values();
    Real* average = ema_generator_->params().values();
    for (std::size_t i = 0; i < generator_->params().size(); ++i) average[i] = decay * average[i] + (Real(1) - decay) * w[i];
  }
  stats.g_loss = loss.val()(0, 0);
  ad::tape().clear();
}

RealScores Trainer::real_scores(const std::vector<Track>& tracks, int count, std::uint64_t seed) {
  ad::check_shape(count >= 2 && count % 2 == 0, "real_scores", "needs an even number of windows (pairs for the joint D)");
  ad::NoGrad no_grad;
  ad::tape().clear();
  const data::WindowSampler sampler(tracks, sampler_options(model_, train_));
  data::Rng rng(seed);
  nn::Rng window_rng(seed + 1);
  const std::vector<TrackMatrix> windows = sampler.sample(count, rng);
  // Every window with the most observed frames training gives (k = max_observed).
  std::vector<Var> positions;
  for (Eigen::Index t = 0; t < windows.front().rows(); ++t) {
    MatMap x = ad::tape().new_value(count, kFrameDim);
    for (int b = 0; b < count; ++b) x.row(b) = windows[static_cast<std::size_t>(b)].row(t).cast<Real>();
    positions.push_back(ad::tape().constant(x));
  }
  const std::vector<Var> features = sequence_features(positions);
  const Scores s =
      discriminators_->score(features, model_.max_observed, draw_windows(model_, static_cast<int>(features.size()), window_rng));
  const RealScores r{s.frame.val().mean(), s.marginal.val().mean(), s.joint.val().mean()};
  ad::tape().clear();
  return r;
}

StepStats Trainer::step() {
  if (train_.lr_step > 0) {
    nn::StepLR(train_.lr_g, train_.lr_step, train_.lr_gamma).apply(*adam_g_, iteration_);
    nn::StepLR(train_.lr_d, train_.lr_step, train_.lr_gamma).apply(*adam_d_, iteration_);
  }
  StepStats stats;
  if (model_.adversarial)
    for (int i = 0; i < train_.d_steps; ++i) discriminator_step(stats);  // the statistics are the last D step's
  generator_step(stats);
  average_statistics(stats);
  stats.iteration = ++iteration_;
  return stats;
}

void Trainer::average_gradients(ad::ParamStore& store) const {
  if (parallel_) parallel_->average(store.grads(), store.size());
}

void Trainer::average_statistics(StepStats& s) const {
  // The gradient norms are already global (taken after the average), and the observed length
  // and burn-in are drawn alike everywhere; the losses and counts are of this process's rows.
  if (!parallel_) return;
  double values[] = {s.d_loss, s.d_frame, s.d_marginal, s.d_joint, s.g_loss, s.g_adversarial, s.g_l2, s.g_reconstruction, s.g_speed,
                     s.g_travel, s.g_spread, double(s.augmented_real), double(s.augmented_fake), double(s.augmented_g)};
  parallel_->average(values);
  const double n = parallel_->size();
  s.d_loss = values[0], s.d_frame = values[1], s.d_marginal = values[2], s.d_joint = values[3];
  s.g_loss = values[4], s.g_adversarial = values[5], s.g_l2 = values[6], s.g_reconstruction = values[7], s.g_speed = values[8];
  s.g_travel = values[9], s.g_spread = values[10];
  s.augmented_real = static_cast<int>(std::lround(values[11] * n));
  s.augmented_fake = static_cast<int>(std::lround(values[12] * n));
  s.augmented_g = static_cast<int>(std::lround(values[13] * n));
}

BatchShare batch_share(int batch, int rank, int size) {
  if (size < 1 || rank < 0 || rank >= size) throw std::invalid_argument("batch_share: rank " + std::to_string(rank) + " of " + std::to_string(size));
  if (batch % (2 * size) != 0)
    throw std::invalid_argument("batch " + std::to_string(batch) + " must be divisible by 2 x " + std::to_string(size) +
                                " processes, so that each holds whole pairs of sequences");
  const int rows = batch / size;
  return {rank * rows, rows};
}

nn::Checkpoint Trainer::checkpoint() const {
  nn::Checkpoint c;
  c.kind = kCheckpointKind;
  c.config = model_.to_text();
  c.stores.push_back(nn::snapshot_store("generator", generator_->params(), adam_g_.get()));
  c.stores.push_back(nn::snapshot_store("discriminators", discriminators_->params(), adam_d_.get()));
  if (ema_generator_) c.stores.push_back(nn::snapshot_store(kAveragedGeneratorStore, ema_generator_->params()));
  c.extra[kTrainConfigKey] = train_.to_text();
  c.extra["iteration"] = std::to_string(iteration_);
  c.extra["rng"] = rng_text(rng_);
  c.extra["data_rng"] = rng_text(data_rng_);
  return c;
}

void Trainer::restore(const nn::Checkpoint& c) {
  check_checkpoint_model(c, model_);
  nn::Rng rng, data_rng;
  rng_from_text(rng, checkpoint_record(c, "rng"));
  rng_from_text(data_rng, checkpoint_record(c, "data_rng"));
  const std::int64_t iteration = checkpoint_iteration_record(c);
  // restore_store checks names and shapes before it copies anything, but if the D store fails
  // after G was restored the trainer is half-restored: callers discard a trainer whose restore
  // threw (the CLI exits).
  const nn::StoreSnapshot& g = c.store("generator");
  const nn::StoreSnapshot& d = c.store("discriminators");
  const nn::StoreSnapshot* averaged = ema_generator_ ? &c.store(kAveragedGeneratorStore) : nullptr;
  nn::restore_store(g, generator_->params(), adam_g_.get());
  nn::restore_store(d, discriminators_->params(), adam_d_.get());
  if (averaged) nn::restore_store(*averaged, ema_generator_->params());
  rng_ = rng;
  data_rng_ = data_rng;
  iteration_ = iteration;
}

}  // namespace models
SUHMO_END
