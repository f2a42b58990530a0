// Scoring of kept snapshots on the validation split during `suhmo train`, and the run's choice
// among them (metrics/selection.hpp has the rule, docs/training.md the whole procedure):
// RUNDIR/validation.csv gets one row per snapshot and RUNDIR/best/checkpoint.bin is a copy of the
// best snapshot so far.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "apps/run_data.hpp"
#include "metrics/selection.hpp"
#include "metrics/validation.hpp"
#include "models/trainer.hpp"

namespace suhmo::cli {

/// Scores one generator on the validation split. Must not touch training's random state.
using SnapshotScorer = std::function<metrics::SnapshotScore(models::Generator&)>;

/// The scorer's options a run's training configuration asks for (--validation-samples).
metrics::ValidationOptions run_scorer_options(const models::TrainConfig& train);

/// The scorer of a run: fitted once on its training and validation tracks. Training scores with
/// run_scorer_options; `suhmo select` may score with other generation seeds or sample counts, to
/// measure how much of a choice is the scorer's own sampling noise.
SnapshotScorer make_snapshot_scorer(const RunData& data, const metrics::ValidationOptions& options);

class SnapshotSelection {
 public:
  /// `resumed_iteration`: the checkpoint's iteration on --resume (rows after it are dropped
  /// and RUNDIR/best is brought back in line with the rows kept), 0 for a new run. `validation`:
  /// the held-out tracks D's scores on real windows are compared on (discriminator_log_path).
  SnapshotSelection(std::string run, SnapshotScorer scorer, std::int64_t resumed_iteration, std::vector<Track> validation);

  /// Scores the snapshot just kept at snapshot_path(run, iteration) with the trainer's averaged
  /// generator (the raw one without --ema), under NoGrad, and, for a GAN (models::Trainer), logs
  /// D's mean scores on real training and validation windows. Prints one line unless quiet.
  void score(models::ModelTrainer& trainer, std::int64_t iteration, bool quiet);

 private:
  void copy_to_best(std::int64_t iteration) const;
  void log_discriminator(models::Trainer& trainer, std::int64_t iteration) const;

  std::string run_;
  SnapshotScorer scorer_;
  metrics::SelectionLog log_;
  std::vector<Track> validation_;
};

}  // namespace suhmo::cli
