#include "apps/run_dir.hpp"

#include <Eigen/Core>
#include <omp.h>

namespace suhmo::cli {

void set_threads(int threads) {
  if (threads < 0 || threads > 256) throw UsageError("--threads must be in [0, 256], got " + std::to_string(threads));
  if (threads == 0) return;
  omp_set_num_threads(threads);
  Eigen::setNbThreads(threads);
}

cxxopts::ParseResult parse_strict(cxxopts::Options& options, int argc, char** argv) {
  auto result = options.parse(argc, argv);
  if (!result.unmatched().empty()) throw UsageError("unexpected argument '" + result.unmatched().front() + "'");
  return result;
}

}  // namespace suhmo::cli
