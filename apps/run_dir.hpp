// Shared CLI helpers: thread setup, flag validation, where the real dataset is found, and the
// layout of a run directory:
//   RUNDIR/checkpoint.bin          the last checkpoint (--checkpoint last)
//   RUNDIR/losses.csv              every iteration's losses
//   RUNDIR/snapshots/ITER/         kept snapshots (--keep-every), a run directory each; ITER has 8 digits
//   RUNDIR/validation.csv          one row per snapshot scored on the validation split
//   RUNDIR/best/                   the selected snapshot, a run directory (--checkpoint best)
//   RUNDIR/synth-data/             the built-in synthetic dataset, when trained on it
//   RUNDIR/lock                    flock'ed by the trainer writing the run; holds its pid
#pragma once

#include <cxxopts.hpp>
#include <cstdint>
#include <string>

#include "apps/command.hpp"

namespace suhmo::cli {

inline std::string checkpoint_path(const std::string& run) { return run + "/checkpoint.bin"; }
inline std::string losses_path(const std::string& run) { return run + "/losses.csv"; }
inline std::string synth_data_path(const std::string& run) { return run + "/synth-data"; }
inline std::string snapshots_path(const std::string& run) { return run + "/snapshots"; }
inline std::string validation_path(const std::string& run) { return run + "/validation.csv"; }
inline std::string best_path(const std::string& run) { return run + "/best"; }
/// D's scores on real training and validation windows at every snapshot (D memorising its data).
inline std::string discriminator_log_path(const std::string& run) { return run + "/discriminator.csv"; }
std::string snapshot_path(const std::string& run, std::int64_t iteration);

/// The `--data` value that selects the built-in synthetic dataset (written into the run
/// directory) instead of a folder.
inline constexpr const char* kSyntheticData = "synthetic";

/// Where `train` and `eval` find a dataset when no --data is given, first hit wins:
///   1. $SUHMO_DATA (an error when set but not a folder),
///   2. ../datasets/landmarks next to the executable's folder (build/suhmo in a source tree,
///      or an installed bin/suhmo with share/suhmo/datasets/landmarks as ../share/...),
///   3. datasets/landmarks of the source tree the executable was built from.
struct DataLocation {
  std::string path;    ///< "" when nothing was found
  std::string origin;  ///< how it was found, for messages and --help
};
DataLocation find_default_data();
/// find_default_data() or a std::runtime_error saying where it looked.
DataLocation default_data();
/// One line for --help: the folder that would be used and why, or that none was found.
std::string describe_default_data();

/// What a run records about its data in every checkpoint's extra records (next to
/// train_config): the dataset folder as given (absolute), its dataset_fingerprint
/// (data/split.hpp), and the identities held out for validation ("a,b,c"; "" = none).
inline constexpr const char* kRunDataKey = "data";
inline constexpr const char* kRunDataFingerprintKey = "data_fingerprint";
inline constexpr const char* kRunValidationKey = "validation_identities";
/// The dataset folder a run directory (or checkpoint file) `model` was trained on, when its last
/// checkpoint records one that still exists; "" otherwise (older runs, moved data, not a run).
std::string run_data_dir(const std::string& model);

/// Which checkpoint of a model `generate`, `eval` and `animate` load (--checkpoint):
///   "" (the default): RUNDIR/best when the run has a selection, else the last checkpoint;
///   "last", "best", or an iteration: RUNDIR/snapshots/ITER.
/// `model` may also be a checkpoint file (then only the default is accepted). Errors name the
/// model and the choice: UsageError for a malformed value, std::runtime_error for a missing one.
struct ResolvedCheckpoint {
  std::string file;         ///< the checkpoint file to load
  std::string description;  ///< e.g. "best (snapshot 00003000, selected on validation)"
};
ResolvedCheckpoint resolve_checkpoint(const std::string& model, const std::string& which);
/// The training iteration a checkpoint file records, -1 when it records none.
std::int64_t checkpoint_iteration(const std::string& file);
/// Help text of the --checkpoint flag, the same for every command.
inline constexpr const char* kCheckpointHelp =
    "which checkpoint of the run: last, best (the snapshot selected on the validation split) or an iteration "
    "(RUNDIR/snapshots/ITER); default: best when the run has one, else last";

/// OpenMP + Eigen threads; 0 = leave the default (OMP_NUM_THREADS or all cores).
void set_threads(int threads);

/// Throws UsageError "--flag must be ..." unless lo <= value <= hi.
template <class T>
void require_range(const char* flag, T value, T lo, T hi) {
  if (value < lo || value > hi)
    throw UsageError(std::string("--") + flag + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                     "], got " + std::to_string(value));
}

/// cxxopts parse that rejects positional arguments (a typo'd flag value would otherwise vanish).
cxxopts::ParseResult parse_strict(cxxopts::Options& options, int argc, char** argv);

}  // namespace suhmo::cli
