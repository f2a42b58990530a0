// Snapshot selection during training: each kept snapshot's scores on the validation split are
// one row of RUNDIR/validation.csv, and the snapshot with the lowest selection score so far is
// the run's choice (RUNDIR/best, loaded by default by generate/eval/animate).
//
// The rule (docs/training.md, "Snapshot selection"): lowest selection score wins; a later
// snapshot must be strictly better to replace an earlier one, and a non-finite score (a
// snapshot whose output cannot be scored) is never selected. So when a run degrades late, its
// last snapshots score worse and an earlier one stays selected.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace suhmo::metrics {

/// One snapshot's validation scores: named metrics (the CSV columns, in order) and the selection
/// score they combine into (lower is better).
struct SnapshotScore {
  std::vector<std::pair<std::string, double>> metrics;
  double selection = 0;
  std::string note;  ///< why the scorer rejected the snapshot, "" when it did not (the last column)
};

/// True when `candidate` replaces `incumbent` (none yet: any finite candidate does).
bool better_snapshot(double candidate, std::optional<double> incumbent);

/// The log of a run's validation.csv: columns iteration, the metrics, selection, best (1 when the
/// row was the best so far when written), note.
class SelectionLog {
 public:
  /// Reads `path` when it exists, keeping only the rows up to `keep_through` (a resumed run
  /// replays the snapshots after its checkpoint) and rewriting the file atomically when rows were
  /// dropped. A row cut short by a kill (no '\n') is dropped. Throws naming the file when its
  /// header has no iteration/selection column.
  SelectionLog(std::string path, std::int64_t keep_through);

  /// Appends the row (the file is rewritten atomically: complete rows only); returns whether the
  /// snapshot is the new best. Throws std::runtime_error naming the file on a write failure or
  /// when the metric names differ from those of the rows already in the file.
  bool add(std::int64_t iteration, const SnapshotScore& score);

  std::optional<std::int64_t> best_iteration() const { return best_iteration_; }
  std::optional<double> best_score() const { return best_score_; }
  std::size_t rows() const { return rows_.size(); }
  const std::string& path() const { return path_; }

 private:
  void write() const;

  std::string path_;
  std::string header_;              // "" until the first row fixes the columns
  std::vector<std::string> rows_;   // complete CSV lines without '\n'
  std::optional<std::int64_t> best_iteration_;
  std::optional<double> best_score_;
};

}  // namespace suhmo::metrics
