#include "apps/snapshot_selection.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "apps/run_dir.hpp"
#include "autograd/tape.hpp"
#include "io/atomic_file.hpp"
#include "io/read_file.hpp"
#include "metrics/validation.hpp"
#include "models/animator.hpp"

namespace suhmo::cli {

namespace fs = std::filesystem;

namespace {

std::vector<TrackMatrix> frames_of(const std::vector<Track>& tracks) {
  std::vector<TrackMatrix> out;
  for (const Track& t : tracks) out.push_back(t.frames);
  return out;
}

}  // namespace

metrics::ValidationOptions run_scorer_options(const models::TrainConfig& train) {
  metrics::ValidationOptions o;
  o.samples = train.validation_samples;
  o.speed_against_train = train.speed_against_train;
  return o;
}

SnapshotScorer make_snapshot_scorer(const RunData& data, const metrics::ValidationOptions& options) {
  // Fitted once: the suite on the training tracks, plausibility calibrated and references cut on
  // the validation tracks. Generation seeds come from the scorer's options, never from the trainer.
  auto scorer = std::make_shared<const metrics::ValidationScorer>(frames_of(data.train), frames_of(data.validation), options);
  return [scorer](models::Generator& g) {
    const metrics::GenerateFn generate = [&g](const Eigen::RowVectorXd& ref, int frames, int samples, std::uint64_t seed) {
      models::AnimatorOptions ao;
      ao.samples = samples;
      ao.seed = seed;
      return models::animate(g, ref, frames, ao);
    };
    const metrics::ValidationScore v = scorer->score(generate);
    metrics::SnapshotScore s;
    s.metrics = {{"admitted", v.admitted ? 1.0 : 0.0},
                 {"max_block_implausible", v.max_block_implausible},
                 {"rare_implausible", v.rare_implausible},
                 {"reference_collapse", v.reference_collapse},
                 {"KMD_40", v.kmd40.value},
                 {"KMD_40_se", v.kmd40.se},
                 {"FMD_40", v.fmd40},
                 {"speed_ratio_40", v.speed_ratio_40},
                 {"speed_ratio_80", v.speed_ratio_80},
                 {"static_share", v.static_share},
                 {"diversity_80", v.diversity_80}};
    for (std::size_t b = 0; b < v.implausible_blocks.size(); ++b)
      s.metrics.emplace_back("implausible_" + std::to_string((b + 1) * scorer->options().block), v.implausible_blocks[b]);
    s.selection = v.selection_score;
    s.note = v.rejected_because;
    return s;
  };
}

namespace {
constexpr const char* kDiscriminatorLogHeader =
    "iteration,frame_train,frame_validation,marginal_train,marginal_validation,joint_train,joint_validation";

/// The discriminator log's lines up to `iteration` (a resumed run replays the later ones); just
/// the header when there is no log yet.
std::string discriminator_log_until(const std::string& path, std::int64_t iteration) {
  std::string kept = std::string(kDiscriminatorLogHeader) + "\n";
  if (!fs::exists(path)) return kept;
  std::istringstream lines(io::read_file(path));
  std::string line;
  if (!std::getline(lines, line) || line != kDiscriminatorLogHeader)
    throw std::runtime_error(path + ": not a discriminator log (its first line is not '" + kDiscriminatorLogHeader + "')");
  while (std::getline(lines, line))
    if (!line.empty() && std::atoll(line.c_str()) <= iteration) kept += line + "\n";
  return kept;
}
}  // namespace

SnapshotSelection::SnapshotSelection(std::string run, SnapshotScorer scorer, std::int64_t resumed_iteration, std::vector<Track> validation)
    : run_(std::move(run)), scorer_(std::move(scorer)), log_(validation_path(run_), resumed_iteration), validation_(std::move(validation)) {
  const std::string d_log = discriminator_log_path(run_);
  if (fs::exists(d_log)) io::write_file_atomic(d_log, discriminator_log_until(d_log, resumed_iteration));
  // A kill between writing a row and copying its snapshot, or a resume from before the best
  // snapshot, can leave RUNDIR/best out of line with the rows kept: the rows decide.
  const std::string best_file = checkpoint_path(best_path(run_));
  std::error_code ec;
  if (!log_.best_iteration()) {
    fs::remove(best_file, ec);
    return;
  }
  if (!fs::exists(best_file) || checkpoint_iteration(best_file) != *log_.best_iteration()) copy_to_best(*log_.best_iteration());
}

void SnapshotSelection::copy_to_best(std::int64_t iteration) const {
  const std::string from = checkpoint_path(snapshot_path(run_, iteration));
  std::error_code ec;
  fs::create_directories(best_path(run_), ec);
  if (ec) throw std::runtime_error("cannot create " + best_path(run_) + ": " + ec.message());
  io::write_file_atomic(checkpoint_path(best_path(run_)), io::read_file(from));
}

void SnapshotSelection::log_discriminator(models::Trainer& trainer, std::int64_t iteration) const {
  // The same number of windows from each side and the same seed at every snapshot, so rows compare.
  constexpr int kWindows = 64;
  models::RealScores train, held_out;
  try {
    train = trainer.real_scores(trainer.training_tracks(), kWindows, 11);
    held_out = trainer.real_scores(validation_, kWindows, 11);
  } catch (const std::invalid_argument&) {
    return;  // no validation track holds a training window: nothing to compare
  }
  char row[256];
  std::snprintf(row, sizeof row, "%lld,%.5g,%.5g,%.5g,%.5g,%.5g,%.5g\n", static_cast<long long>(iteration), train.frame, held_out.frame,
                train.marginal, held_out.marginal, train.joint, held_out.joint);
  const std::string path = discriminator_log_path(run_);
  io::write_file_atomic(path, discriminator_log_until(path, iteration - 1) + row);
}

void SnapshotSelection::score(models::ModelTrainer& trainer, std::int64_t iteration, bool quiet) {
  const auto t0 = std::chrono::steady_clock::now();
  // The variational baselines have no discriminator.
  if (auto* gan = dynamic_cast<models::Trainer*>(&trainer); gan && !validation_.empty()) log_discriminator(*gan, iteration);
  metrics::SnapshotScore s;
  {
    ad::NoGrad no_grad;
    s = scorer_(trainer.averaged_generator());
  }
  const bool best = log_.add(iteration, s);
  if (best) copy_to_best(iteration);
  if (!quiet) {
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("validation at iteration %lld: selection score %.4g (%.1fs, %s)%s%s\n", static_cast<long long>(iteration), s.selection,
                seconds, validation_path(run_).c_str(), best ? "; the best so far, copied to " : "", best ? best_path(run_).c_str() : "");
    std::fflush(stdout);
  }
}

}  // namespace suhmo::cli
