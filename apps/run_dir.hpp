// Shared CLI helpers: thread setup, flag validation, and the layout of a run directory
// (RUNDIR/checkpoint.bin, RUNDIR/losses.csv, RUNDIR/synth-data/ when trained on built-in data).
#pragma once

#include <cxxopts.hpp>
#include <string>

#include "apps/command.hpp"

namespace suhmo::cli {

inline std::string checkpoint_path(const std::string& run) { return run + "/checkpoint.bin"; }
inline std::string losses_path(const std::string& run) { return run + "/losses.csv"; }
inline std::string synth_data_path(const std::string& run) { return run + "/synth-data"; }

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
