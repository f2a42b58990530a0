// What the trainer needs of the other processes of a data-parallel run (dist/ implements it on
// MPI; apps/ passes it in): every process holds the whole model and draws the whole batch from
// the same random stream, keeps its own share of the rows, and after each backward pass the
// processes' gradients are averaged, so that every process takes the same optimiser step.
//
// Why an average gives the single-process step: every loss term is a mean over the batch's rows
// (or, like the velocity moments, a function of such means made global with
// ad::batch_mean_over_rows), each process holds the same number of rows, so the batch's mean is
// the mean of the processes' means, and so is its gradient.
#pragma once

#include <cstddef>
#include <span>

#include "autograd/real.hpp"

SUHMO_BEGIN
namespace models {

class DataParallel {
 public:
  virtual ~DataParallel() = default;
  virtual int rank() const = 0;  ///< 0 .. size() - 1
  virtual int size() const = 0;
  /// Replaces `count` values, in place and on every process, by their mean over the processes:
  /// one collective call for the whole span (a store's contiguous gradient buffer).
  virtual void average(Real* values, std::size_t count) = 0;
  /// The same for a few statistics (losses for the log).
  virtual void average(std::span<double> values) = 0;
};

/// Rows [first, first + rows) of a batch of `batch` rows: this process's share.
struct BatchShare {
  int first = 0;
  int rows = 0;
};

/// The share of process `rank` of `size`: equal and even (pairs of sequences, rows 2k and 2k+1,
/// stay on one process). Throws std::invalid_argument unless 2 size divides batch.
BatchShare batch_share(int batch, int rank, int size);

}  // namespace models
SUHMO_END
