// suhmo select: scores every kept snapshot of a finished run on its validation split again, with
// this binary's validation scorer, and says which one the rule chooses. Training scores each
// snapshot once, as it is kept; when the scorer changes (other references, another rule), a run
// need not be trained again to be chosen by it, because the scorer reads nothing of training's
// random state (apps/snapshot_selection.hpp). By default only prints (and with --csv writes the
// rows); --apply makes the choice the run's: RUNDIR/validation.csv and RUNDIR/best are replaced,
// the previous validation.csv kept as validation.csv.previous.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>

#include "apps/cli_files.hpp"
#include "apps/run_data.hpp"
#include "apps/run_dir.hpp"
#include "apps/snapshot_selection.hpp"
#include "autograd/tape.hpp"
#include "data/split.hpp"
#include "io/atomic_file.hpp"
#include "io/dir_lock.hpp"
#include "io/read_file.hpp"
#include "metrics/selection.hpp"
#include "metrics/validation.hpp"
#include "models/animator.hpp"
#include "models/config.hpp"
#include "nn/checkpoint.hpp"

namespace suhmo::cli {
namespace {

namespace fs = std::filesystem;

/// The kept snapshots' iterations, in increasing order.
std::vector<std::int64_t> snapshot_iterations(const std::string& run) {
  std::vector<std::int64_t> out;
  const std::string dir = snapshots_path(run);
  if (!fs::is_directory(dir)) throw std::runtime_error(run + " has no snapshots (" + dir + "): it was trained without --keep-every");
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() == 8 && name.find_first_not_of("0123456789") == std::string::npos && fs::exists(checkpoint_path(e.path().string())))
      out.push_back(std::stoll(name));
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) throw std::runtime_error(dir + " holds no snapshot checkpoint");
  return out;
}

int run_select(int argc, char** argv) {
  cxxopts::Options opts(argv[0],
                        "Score every kept snapshot of a run on its validation split again, with this binary's validation scorer,\n"
                        "and choose among them by the selection rule (docs/training.md, \"Data, validation split and snapshot selection\").\n"
                        "Prints one line per snapshot and the choice; changes nothing in the run unless --apply.");
  const std::string training_seed = std::to_string(metrics::ValidationOptions{}.seed);
  const auto* pace_setting = models::find_setting(models::TrainConfig::settings(), "speed_against_train");
  // clang-format off
  opts.add_options()
    ("model", "run directory trained with --keep-every and a validation split", cxxopts::value<std::string>())
    ("csv", "write the rows (the columns of RUNDIR/validation.csv) to this new file", cxxopts::value<std::string>())
    ("apply", "make the choice the run's: replace RUNDIR/validation.csv (the old one kept as validation.csv.previous) "
              "and RUNDIR/best")
    ("scorer-seed", "generation seed of the scorer (training's: " + training_seed + "); another seed measures how much of "
                    "the choice is the scorer's own sampling noise", cxxopts::value<long long>()->default_value(training_seed))
    ("samples", "sequences generated per reference (default: the run's --validation-samples)", cxxopts::value<int>())
    ("speed-against-train", "true: the speed ratio divides by the training tracks' pace; false: by the validation "
                            "references' own (default: the run's --speed-against-train)",
     cxxopts::value<std::string>()->implicit_value("true"), pace_setting->value_name)
    ("data", "the run's dataset, moved: a folder with the content the run recorded (default: the folder it recorded)",
     cxxopts::value<std::string>(), "DIR")
    ("threads", "OpenMP threads (0 = default)", cxxopts::value<int>()->default_value("0"))
    ("h,help", "show this help");
  // clang-format on
  auto a = parse_strict(opts, argc, argv);
  if (a.count("help")) {
    std::printf("%s\n", opts.help().c_str());
    return 0;
  }
  if (!a.count("model")) throw UsageError("--model RUNDIR is required");
  const std::string run = a["model"].as<std::string>();
  if (!fs::is_directory(run)) throw UsageError("--model " + run + " is not a run directory");
  const std::string csv = a.count("csv") ? a["csv"].as<std::string>() : "";
  if (a.count("csv") && csv.empty()) throw UsageError("--csv needs a file path");
  if (!csv.empty() && fs::exists(csv)) throw UsageError("--csv " + csv + " exists; name a new file");
  require_files({{"--csv", csv}}, {});
  const bool apply = a.count("apply") > 0;
  const long long scorer_seed = a["scorer-seed"].as<long long>();
  if (scorer_seed < 0) throw UsageError("--scorer-seed must be >= 0, got " + std::to_string(scorer_seed));
  set_threads(a["threads"].as<int>());

  const std::string last = checkpoint_path(run);
  if (!fs::exists(last)) throw std::runtime_error(run + " has no checkpoint.bin: not a run directory");
  // No trainer may write the run meanwhile; with --apply this process writes it.
  const io::DirectoryLock lock(run);
  const nn::Checkpoint checkpoint = nn::load_checkpoint(last);
  if (!checkpoint.extra.count(kRunDataKey))
    throw std::runtime_error(last + " does not record the run's dataset and validation split, so they cannot be rebuilt");
  // The scorer training used, from the run's configuration (older runs: the scorer of their time).
  const auto train_text = checkpoint.extra.find(models::kTrainConfigKey);
  if (train_text == checkpoint.extra.end()) throw std::runtime_error(last + " has no training configuration");
  models::TrainConfig train;
  try {
    train = models::TrainConfig::parse(train_text->second);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(last + ": its training configuration: " + e.what());
  }
  const metrics::ValidationOptions training_scorer = run_scorer_options(train);
  if (a.count("samples")) {  // the range of --validation-samples
    train.validation_samples = a["samples"].as<int>();
    try {
      models::find_setting(models::TrainConfig::settings(), "validation_samples")->check_range(train);
    } catch (const models::SettingError& e) {
      throw UsageError("--samples " + e.problem());
    }
  }
  if (a.count("speed-against-train")) {  // parsed as the training setting's own text
    try {
      pace_setting->set(train, a["speed-against-train"].as<std::string>());
    } catch (const models::SettingError& e) {
      throw UsageError("--speed-against-train " + e.problem());
    }
  }
  metrics::ValidationOptions scorer_options = run_scorer_options(train);
  scorer_options.seed = static_cast<std::uint64_t>(scorer_seed);
  const bool training_scorer_used = scorer_options.seed == training_scorer.seed && scorer_options.samples == training_scorer.samples &&
                                    scorer_options.speed_against_train == training_scorer.speed_against_train;
  auto pace_of = [](const metrics::ValidationOptions& o) { return o.speed_against_train ? "the training tracks' pace" : "the references' own pace"; };
  // A run's rows all come from the scorer training uses, so the rows a --resume adds compare with them.
  if (apply && !training_scorer_used)
    throw UsageError("--apply makes the rows the run's, so it takes the scorer training used (seed " + training_seed + ", " +
                     std::to_string(training_scorer.samples) + " samples, speed against " + pace_of(training_scorer) + ")");
  // The rows must be those of the people the run held out, so moved data must be the same data.
  RunDataRequest request;
  if (a.count("data")) {
    request.data = a["data"].as<std::string>();
    request.allow_other_data = true;
    if (!fs::is_directory(*request.data)) throw UsageError("--data " + *request.data + " is not a folder");
  }
  RunData data;
  try {
    data = prepare_resumed_run_data(request, run, checkpoint);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("the run's validation split cannot be rebuilt: ") + e.what() +
                             (request.data ? "" : " (select: --data DIR names the same data, moved)"));
  }
  if (const auto recorded = checkpoint.extra.find(kRunDataFingerprintKey);
      request.data && recorded != checkpoint.extra.end() && recorded->second != data.fingerprint)
    throw UsageError("--data " + *request.data + " is not the data " + run + " was trained on (fingerprint " + data.fingerprint +
                     ", recorded " + recorded->second + ")");
  if (data.validation.empty()) throw std::runtime_error(run + " was trained without a validation split: there is nothing to choose on");
  const std::vector<std::int64_t> iterations = snapshot_iterations(run);
  std::printf("suhmo select: %s, %zu snapshots, validation split %s (%zu tracks) of %s\n", run.c_str(), iterations.size(),
              data::join_identities(data.validation_identities).c_str(), data.validation.size(), data.dir.c_str());
  if (!training_scorer_used)
    std::printf("scorer: seed %llu, %d samples per reference, speed against %s (training's: seed %llu, %d, %s), so the rows differ "
                "from training's\n",
                static_cast<unsigned long long>(scorer_options.seed), scorer_options.samples, pace_of(scorer_options),
                static_cast<unsigned long long>(training_scorer.seed), training_scorer.samples, pace_of(training_scorer));
  const SnapshotScorer scorer = make_snapshot_scorer(data, scorer_options);

  // The rows go to a scratch file in the run first, so a kill leaves the run as it was; it is gone
  // when this returns or throws (once renamed into place there is nothing left to remove).
  const std::string scratch = run + "/validation.csv.select";
  struct RemovedOnExit {
    std::string path;
    ~RemovedOnExit() {
      std::error_code ignored;
      fs::remove(path, ignored);
    }
  } const scratch_guard{scratch};
  std::error_code ec;
  fs::remove(scratch, ec);
  std::optional<std::int64_t> chosen;
  {
    metrics::SelectionLog log(scratch, 0);
    for (std::int64_t it : iterations) {
      const std::string file = checkpoint_path(snapshot_path(run, it));
      models::LoadedGenerator g = models::load_generator(file);
      metrics::SnapshotScore s;
      {
        ad::NoGrad no_grad;
        s = scorer(*g.generator);
      }
      const bool best = log.add(it, s);
      std::printf("snapshot %lld: selection score %.4g%s%s\n", static_cast<long long>(it), s.selection,
                  s.note.empty() ? "" : ", rejected: ", s.note.c_str());
      std::fflush(stdout);
      if (best) chosen = it;
    }
  }
  if (!chosen)
    throw std::runtime_error("no snapshot of " + run + " could be scored (every score is non-finite)");
  std::printf("chosen: snapshot %lld (%s)\n", static_cast<long long>(*chosen), checkpoint_path(snapshot_path(run, *chosen)).c_str());
  const std::string before = checkpoint_path(best_path(run));
  if (const std::int64_t so_far = fs::exists(before) ? checkpoint_iteration(before) : -1; so_far >= 0)
    std::printf("the run's selection so far: snapshot %lld\n", static_cast<long long>(so_far));
  if (!csv.empty()) {
    io::write_file_atomic(csv, io::read_file(scratch));
    std::printf("wrote %s\n", csv.c_str());
  }
  if (apply) {
    const std::string current = validation_path(run);
    if (fs::exists(current)) io::write_file_atomic(current + ".previous", io::read_file(current));
    // The rows first: they decide, and a later --resume brings RUNDIR/best in line with them.
    fs::rename(scratch, current);
    fs::create_directories(best_path(run), ec);
    if (ec) throw std::runtime_error("cannot create " + best_path(run) + ": " + ec.message());
    io::write_file_atomic(before, io::read_file(checkpoint_path(snapshot_path(run, *chosen))));
    std::printf("applied: %s and %s\n", current.c_str(), before.c_str());
  }
  return 0;
}

}  // namespace

SUHMO_COMMAND("select", "score a run's snapshots on its validation split again and choose among them", run_select);

}  // namespace suhmo::cli
