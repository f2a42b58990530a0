// parallel_for: an OpenMP loop over rows that forks only when asked to (enough work) and when a
// fork is possible. Unlike `#pragma omp parallel for if(...)`, a false condition costs nothing:
// libgomp still builds (and heap-allocates) a one-thread team for an if(false) region.
#pragma once

#include <omp.h>

#include "autograd/real.hpp"

SUHMO_BEGIN
namespace ad {

/// Element-wise work below this many scalars stays on the calling thread.
inline constexpr Index kParallelElements = Index(1) << 15;

template <class F>
void parallel_for(Index n, bool worth_it, F&& f) {
  if (worth_it && n > 1 && omp_get_max_threads() > 1 && !omp_in_parallel()) {
#pragma omp parallel for schedule(static)
    for (Index i = 0; i < n; ++i) f(i);
  } else {
    for (Index i = 0; i < n; ++i) f(i);
  }
}

}  // namespace ad
SUHMO_END
