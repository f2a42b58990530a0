#include "apps/run_dir.hpp"

#include <Eigen/Core>
#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include "nn/checkpoint.hpp"

namespace suhmo::cli {

namespace fs = std::filesystem;

std::string snapshot_path(const std::string& run, std::int64_t iteration) {
  char name[32];
  std::snprintf(name, sizeof name, "%08lld", static_cast<long long>(iteration));
  return snapshots_path(run) + "/" + name;
}

namespace {

bool is_dataset(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / "manifest.csv", ec);
}

}  // namespace

DataLocation find_default_data() {
  if (const char* env = std::getenv("SUHMO_DATA"); env != nullptr && *env != '\0') {
    std::error_code ec;
    if (!fs::is_directory(env, ec)) throw std::runtime_error(std::string("SUHMO_DATA=") + env + " is not a dataset folder");
    return {env, "SUHMO_DATA"};
  }
  // The executable's own location, so a build or an install finds the data it was shipped with
  // whatever the working directory; the compile-time source tree covers binaries copied elsewhere.
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    for (const fs::path& candidate : {exe.parent_path().parent_path() / "datasets" / "landmarks",
                                      exe.parent_path().parent_path() / "share" / "suhmo" / "datasets" / "landmarks"})
      if (is_dataset(candidate)) return {candidate.lexically_normal().string(), "bundled, next to " + exe.string()};
  }
#ifdef SUHMO_SOURCE_DIR
  const fs::path source = fs::path(SUHMO_SOURCE_DIR) / "datasets" / "landmarks";
  if (is_dataset(source)) return {source.lexically_normal().string(), "bundled, in the source tree " SUHMO_SOURCE_DIR};
#endif
  return {};
}

DataLocation default_data() {
  DataLocation d = find_default_data();
  if (d.path.empty())
    throw std::runtime_error(
        "no --data given and no bundled dataset found (looked at $SUHMO_DATA, ../datasets/landmarks next to the executable"
#ifdef SUHMO_SOURCE_DIR
        " and " SUHMO_SOURCE_DIR "/datasets/landmarks"
#endif
        "); pass --data DIR, or --data synthetic for the built-in synthetic data");
  return d;
}

std::string describe_default_data() {
  try {
    const DataLocation d = find_default_data();
    if (d.path.empty()) return "none found: pass --data DIR";
    return d.path + " (" + d.origin + ")";
  } catch (const std::exception& e) {
    return e.what();
  }
}

std::string run_data_dir(const std::string& model) {
  std::error_code ec;
  const std::string file = fs::is_directory(model, ec) ? checkpoint_path(model) : model;
  if (!fs::is_regular_file(file, ec)) return "";
  try {
    const nn::Checkpoint c = nn::load_checkpoint(file);
    const auto it = c.extra.find(kRunDataKey);
    if (it == c.extra.end() || !fs::is_directory(it->second, ec)) return "";
    return it->second;
  } catch (const std::exception&) {
    return "";  // the model is loaded (and its errors reported) by the caller
  }
}

ResolvedCheckpoint resolve_checkpoint(const std::string& model, const std::string& which) {
  std::error_code ec;
  if (!fs::exists(model, ec)) throw std::runtime_error("--model " + model + ": no such run directory or checkpoint");
  if (!fs::is_directory(model, ec)) {
    if (!which.empty())
      throw UsageError("--checkpoint " + which + " needs a run directory; --model " + model + " is a checkpoint file");
    return {model, "checkpoint file"};
  }
  const auto have = [&](const std::string& dir) { return fs::is_regular_file(checkpoint_path(dir), ec); };
  if (which.empty()) {
    if (have(best_path(model))) return {checkpoint_path(best_path(model)), "best (the snapshot selected on the validation split)"};
    return {checkpoint_path(model), "last (the run has no selected snapshot)"};
  }
  if (which == "last") return {checkpoint_path(model), "last"};
  if (which == "best") {
    if (!have(best_path(model)))
      throw std::runtime_error("--checkpoint best: " + model + " has no selected snapshot (no " + best_path(model) +
                               "/checkpoint.bin; runs select one when they keep snapshots, --keep-every, and have a validation "
                               "split); use --checkpoint last");
    return {checkpoint_path(best_path(model)), "best (the snapshot selected on the validation split)"};
  }
  const bool digits = !which.empty() && which.size() <= 12 && std::all_of(which.begin(), which.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits) throw UsageError("--checkpoint must be last, best or an iteration number, got '" + which + "'");
  const std::int64_t iteration = std::stoll(which);
  std::vector<std::string> kept;
  if (fs::is_directory(snapshots_path(model), ec))
    for (const fs::directory_entry& e : fs::directory_iterator(snapshots_path(model), ec))
      if (have(e.path().string())) kept.push_back(e.path().filename().string());
  if (kept.empty())
    throw std::runtime_error("--checkpoint " + which + ": " + model + " has no snapshots (" + snapshots_path(model) +
                             " is empty or absent; train with --keep-every N to keep them)");
  const std::string dir = snapshot_path(model, iteration);
  if (!have(dir)) {
    std::sort(kept.begin(), kept.end());
    std::string list;
    for (std::size_t i = 0; i < kept.size(); ++i) {
      if (i == 6 && kept.size() > 8) {
        list += ", ..., " + kept.back();
        break;
      }
      list += (i ? ", " : "") + kept[i];
    }
    throw std::runtime_error("--checkpoint " + which + ": " + model + " has no snapshot at iteration " + std::to_string(iteration) +
                             " (kept: " + list + ")");
  }
  return {checkpoint_path(dir), "snapshot " + fs::path(dir).filename().string()};
}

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
