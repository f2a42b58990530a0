#include "apps/run_dir.hpp"

#include <Eigen/Core>
#include <omp.h>

#include <algorithm>
#include <cctype>
#include <map>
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

namespace {

/// The flag that `value` was given to on the command line ("--frames"), or "" when not found.
std::string flag_of_value(int argc, char** argv, const std::string& value) {
  for (int i = 1; i < argc; ++i) {
    const std::string token = argv[i];
    const std::size_t eq = token.find('=');
    if (token.rfind("--", 0) == 0 && eq != std::string::npos && token.substr(eq + 1) == value) return token.substr(0, eq);
    if (token == value && i > 1 && argv[i - 1][0] == '-') return argv[i - 1];
  }
  return "";
}

bool looks_hexadecimal(const std::string& v) {
  std::size_t i = v.size() > 0 && (v[0] == '-' || v[0] == '+') ? 1 : 0;
  if (v.size() < i + 3 || v[i] != '0' || (v[i + 1] != 'x' && v[i + 1] != 'X')) return false;
  return std::all_of(v.begin() + static_cast<std::ptrdiff_t>(i + 2), v.end(), [](char c) { return std::isxdigit(static_cast<unsigned char>(c)); });
}

}  // namespace

cxxopts::ParseResult parse_strict(cxxopts::Options& options, int argc, char** argv) {
  cxxopts::ParseResult result;
  try {
    result = options.parse(argc, argv);
  } catch (const cxxopts::exceptions::incorrect_argument_type& e) {
    // cxxopts names the value but not the flag: find the flag it was given to.
    const std::string message = e.what();
    for (int i = 1; i < argc; ++i) {
      std::string value = argv[i];
      if (const std::size_t eq = value.find('='); value.rfind("--", 0) == 0 && eq != std::string::npos) value = value.substr(eq + 1);
      if (message.find("\u2018" + value + "\u2019") == std::string::npos && message.find("'" + value + "'") == std::string::npos) continue;
      const std::string flag = flag_of_value(argc, argv, value);
      if (!flag.empty()) throw UsageError(flag + ": '" + value + "' is not a valid value (see --help)");
    }
    throw;
  }
  if (!result.unmatched().empty()) throw UsageError("unexpected argument '" + result.unmatched().front() + "'");
  std::map<std::string, int> given;
  for (const cxxopts::KeyValue& kv : result.arguments()) {
    // A repeated flag would silently keep only its last value.
    if (++given[kv.key()] == 2) throw UsageError("--" + kv.key() + " is given more than once");
    // cxxopts reads 0x10 as 16; a number in any other base than ten is far more likely a typo.
    if (looks_hexadecimal(kv.value()))
      throw UsageError("--" + kv.key() + " '" + kv.value() + "': write numbers in decimal");
  }
  return result;
}

std::int64_t checkpoint_iteration(const std::string& file) {
  const nn::Checkpoint c = nn::load_checkpoint(file);
  const auto it = c.extra.find("iteration");
  return it == c.extra.end() ? -1 : std::atoll(it->second.c_str());
}

}  // namespace suhmo::cli
