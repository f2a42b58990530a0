// ProcessGroup on MPI (built with SUHMO_MPI). Every collective is one MPI call on MPI_COMM_WORLD.
#include <mpi.h>

#include <chrono>
#include <cstdlib>
#include <string>

#include "dist/process_group.hpp"

SUHMO_BEGIN
namespace dist {

std::atomic<bool> ProcessGroup::waiting_{false};

namespace {

/// A launcher's variables: Open MPI's mpirun, PMIx (srun --mpi=pmix, prun), PMI-2 (srun --mpi=pmi2).
bool started_by_launcher() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK"})
    if (std::getenv(name)) return true;
  return false;
}

std::string error_text(int code) {
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, text, &length);
  return std::string(text, static_cast<std::size_t>(length));
}

/// Marks the wait for the other processes, and turns an MPI error into PeerLost.
class Collective {
 public:
  Collective(std::atomic<bool>& waiting, const char* what, int rank) : waiting_(waiting), what_(what), rank_(rank) {
    waiting_.store(true, std::memory_order_relaxed);
  }
  ~Collective() { waiting_.store(false, std::memory_order_relaxed); }
  void check(int code) const {
    if (code == MPI_SUCCESS) return;
    throw PeerLost("rank " + std::to_string(rank_) + ": " + what_ + " with the other ranks failed (a rank died, was killed or is " +
                   "unreachable): " + error_text(code));
  }

 private:
  std::atomic<bool>& waiting_;
  const char* what_;
  int rank_;
};

constexpr MPI_Datatype real_type() { return sizeof(Real) == 4 ? MPI_FLOAT : MPI_DOUBLE; }

}  // namespace

bool ProcessGroup::available() { return true; }

ProcessGroup& ProcessGroup::world() {
  static ProcessGroup group;
  return group;
}

ProcessGroup::ProcessGroup() {
  launched_ = started_by_launcher();
  if (!launched_) return;
  int provided = 0;
  // Only the main thread calls MPI (OpenMP threads work between the calls).
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  if (const char* tasks = std::getenv("SLURM_NTASKS"); tasks && std::getenv("SLURM_STEP_ID") && std::atoi(tasks) != size_)
    throw std::runtime_error("srun started " + std::string(tasks) + " tasks but MPI sees " + std::to_string(size_) +
                             " (each alone): launch with srun --mpi=pmix (or mpirun)");
}

ProcessGroup::~ProcessGroup() {
  int finalized = 0;
  if (launched_ && (MPI_Finalized(&finalized), !finalized)) MPI_Finalize();
}

void ProcessGroup::average(Real* values, std::size_t count) {
  if (!launched_ || size_ == 1) return;
  const auto start = std::chrono::steady_clock::now();
  {
    Collective c(waiting_, "the gradient all-reduce", rank_);
    c.check(MPI_Allreduce(MPI_IN_PLACE, values, static_cast<int>(count), real_type(), MPI_SUM, MPI_COMM_WORLD));
  }
  const Real inverse = Real(1) / static_cast<Real>(size_);
  for (std::size_t i = 0; i < count; ++i) values[i] *= inverse;
  average_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  average_calls_ += 1;
  average_bytes_ += static_cast<std::int64_t>(count * sizeof(Real));
}

void ProcessGroup::average(std::span<double> values) {
  if (!launched_ || size_ == 1) return;
  Collective c(waiting_, "the statistics all-reduce", rank_);
  c.check(MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD));
  for (double& v : values) v /= size_;
}

int ProcessGroup::largest(int value) {
  if (!launched_ || size_ == 1) return value;
  int local = value, global = 0;
  Collective c(waiting_, "the stop-request all-reduce", rank_);
  c.check(MPI_Allreduce(&local, &global, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD));
  return global;
}

std::string ProcessGroup::broadcast(const std::string& bytes) {
  if (!launched_ || size_ == 1) return bytes;
  Collective c(waiting_, "the start-up broadcast", rank_);
  unsigned long long length = bytes.size();
  c.check(MPI_Bcast(&length, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD));
  std::string out = root() ? bytes : std::string(length, '\0');
  // MPI counts are int: large messages go in pieces.
  constexpr std::size_t kPiece = std::size_t(1) << 30;
  for (std::size_t at = 0; at < length; at += kPiece) {
    const int n = static_cast<int>(std::min<std::size_t>(kPiece, length - at));
    c.check(MPI_Bcast(out.data() + at, n, MPI_BYTE, 0, MPI_COMM_WORLD));
  }
  return out;
}

void ProcessGroup::abort(int code) {
  if (launched_) MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);
}

}  // namespace dist
SUHMO_END
