// The processes of one `suhmo train` run: MPI's world when the program was started by mpirun or
// srun (a build with SUHMO_MPI), otherwise this process alone. The only place suhmo calls MPI.
//
// Faults: collective calls return MPI's errors instead of aborting (MPI_ERRORS_RETURN), so a
// failed one (a rank died, a link broke) throws PeerLost, which names the call. Open MPI's
// mpirun usually ends the job first: it notices the dead rank, names it, and sends SIGTERM to the
// others; apps/cmd_train.cpp turns that into its own message while a collective is waiting.
#pragma once

#include <atomic>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>

#include "models/data_parallel.hpp"

SUHMO_BEGIN
namespace dist {

/// A collective call failed: another process is gone or unreachable.
class PeerLost : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ProcessGroup final : public models::DataParallel {
 public:
  /// The world of this program; MPI is initialised on the first call when a launcher started
  /// it (mpirun, srun), and never otherwise. Throws std::runtime_error when the launcher and
  /// MPI disagree (srun without --mpi=pmix).
  static ProcessGroup& world();

  /// True when the binary was built with MPI.
  static bool available();
  /// True when started by mpirun/srun (even with one process).
  bool launched() const { return launched_; }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  bool root() const { return rank_ == 0; }

  void average(Real* values, std::size_t count) override;
  void average(std::span<double> values) override;
  /// The largest of every process's `value`, on every process (e.g. a stop request).
  int largest(int value);
  /// `bytes` of the root, on every process.
  std::string broadcast(const std::string& bytes);
  /// Ends every process of the job at once (MPI_Abort), for failures the others cannot see.
  [[noreturn]] void abort(int code);

  /// Seconds spent in average(Real*) (the gradient all-reduces) and their count and bytes: the
  /// communication share of an iteration (suhmo bench --mpi).
  double average_seconds() const { return average_seconds_; }
  std::int64_t average_calls() const { return average_calls_; }
  std::int64_t average_bytes() const { return average_bytes_; }
  void reset_timers() { average_seconds_ = 0, average_calls_ = 0, average_bytes_ = 0; }

  /// True while a collective call waits for the other processes (read by signal handlers).
  static bool waiting() { return waiting_.load(std::memory_order_relaxed); }

  ~ProcessGroup() override;

 private:
  ProcessGroup();
  bool launched_ = false;
  int rank_ = 0, size_ = 1;
  double average_seconds_ = 0;
  std::int64_t average_calls_ = 0, average_bytes_ = 0;
  static std::atomic<bool> waiting_;
};

/// Identifies this binary for the start-up check that all processes run the same program:
/// version, precision, configuration and checkpoint format versions, compiler and build flags.
std::string build_identity();

}  // namespace dist
SUHMO_END
