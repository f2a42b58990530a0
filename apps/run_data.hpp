// The data of a training run: which folder (bundled, given, or the built-in synthetic data),
// its fingerprint, and the validation split held out of it; recorded in every checkpoint so that
// --resume continues on exactly that data (apps/run_dir.hpp names the records).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "data/landmarks.hpp"
#include "nn/checkpoint.hpp"

namespace suhmo::cli {

struct RunData {
  std::string dir;          ///< absolute path of the dataset folder
  std::string origin;       ///< how it was chosen, for the progress line
  std::string fingerprint;  ///< data::dataset_fingerprint(dir)
  std::vector<Track> train, validation;
  std::vector<std::string> validation_identities;
  double validation_share = 0;  ///< the share that was applied (0 when none)
};

struct RunDataRequest {
  std::optional<std::string> data;  ///< --data: a folder or "synthetic"; none = the run's or the bundled one
  std::string split = "train";
  std::optional<double> validation_share;  ///< --validation-share when given
  double default_share = 0.2;              ///< applied only when the data has >= 2 identities
  bool allow_other_data = false;           ///< --resume-on-other-data: on --resume, accept data other than the run's
};

/// A new run: resolves the folder (writing the synthetic data into `run` when asked for) and
/// splits off the validation identities. Errors name the flag or the dataset.
RunData prepare_new_run_data(const RunDataRequest& request, const std::string& run);

/// A resumed run: the folder, fingerprint and validation identities recorded in `checkpoint`.
/// A --data naming another folder, or a folder whose content no longer matches the fingerprint,
/// is refused unless `allow_other_data`; then the run goes on with the given (or changed) data,
/// holding out the same validation identities, and records that data from now on. Runs from
/// before the data was recorded need --data and get share 0 unless asked.
RunData prepare_resumed_run_data(const RunDataRequest& request, const std::string& run, const nn::Checkpoint& checkpoint);

/// Writes the records into a checkpoint's extra map.
void record_run_data(nn::Checkpoint& checkpoint, const RunData& data);

}  // namespace suhmo::cli
