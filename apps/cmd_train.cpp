// suhmo train: trains SUHMo (either variant, or a baseline/ablation) into a run directory, with
// progress on the terminal, a CSV of every loss, atomic checkpoints, --resume, and a clean stop
// on SIGINT/SIGTERM (checkpoint saved) or on a non-finite loss (last good checkpoint kept).
// The model and training settings and their flags come from the tables in models/ (see
// models/model_settings.inc); this file adds the flags that drive a run and the presets.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <utility>
#include <vector>

#include "apps/run_data.hpp"
#include "apps/run_dir.hpp"
#include "apps/settings_cli.hpp"
#include "apps/snapshot_selection.hpp"
#include "data/dataset.hpp"
#include "data/split.hpp"
#include "data/synth.hpp"
#include "io/atomic_file.hpp"
#include "models/model_trainer.hpp"
#include "models/vae_trainer.hpp"

namespace suhmo::cli {
namespace {

namespace fs = std::filesystem;
using models::ModelConfig;
using models::TrainConfig;

std::atomic<int> g_stop_signal{0};
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

/// A preset: values for settings of either configuration, applied before the flags (which
/// override them). docs/training.md has the measurements behind the cpu preset.
struct Preset {
  const char* name;
  const char* purpose;
  std::vector<std::pair<const char*, const char*>> values;
};

const std::vector<Preset>& presets() {
  static const std::vector<Preset> list{
      {"cpu",
       "sized so that 2 cores train a model that moves like the data in about half an hour",
       {{"hidden", "64"}, {"embed", "64"}, {"embed_d", "32"}, {"d_variant", "rnn"}, {"anchor_input", "1"},
        {"output_space", "pose_expression"}, {"expression_modes", "8"}, {"expression_bound", "1"}, {"scaled_steps", "1"}, {"velocity_modes", "24"},
        {"mean_reversion", "0.05"}, {"batch", "16"}, {"lr_g", "5e-4"}, {"lr_d", "2e-4"}, {"iters", "6000"}, {"burn_in", "360"},
        {"lambda_speed", "3"}, {"keep_every", "500"}}},
      {"paper",
       "the paper's setting (section 4.1)",
       {{"hidden", "1024"}, {"embed", "1024"}, {"embed_d", "128"}, {"batch", "120"}, {"lr_g", "2e-5"}, {"lr_d", "1e-5"},
        {"lr_step", "60000"}, {"lr_gamma", "0.1"}, {"iters", "90000"}}},
  };
  return list;
}

/// A preset's values that describe the full model, not a baseline: when the baseline is asked for
/// on the command line, these go back to their defaults unless they are given too. The delta
/// baseline predicts offsets, so velocity modes, mean reversion and the pose + expression space do
/// not apply to it; the L2-only baseline is the L2 term alone, without moment matching; the
/// paper's landmark output (--output-space landmarks) has no pose + expression settings.
struct BaselineReset {
  const char* key;
  const char* value;
  std::vector<const char*> resets;
};
const std::vector<BaselineReset> kBaselineResets{
    {"delta", "1", {"velocity_modes", "mean_reversion", "output_space", "expression_modes", "expression_bound", "scaled_steps"}},
    {"output_space", "pose_expression", {"velocity_modes"}},  // it replaces the velocity
    {"output_space", "landmarks", {"expression_modes", "expression_bound", "scaled_steps"}},  // the paper's output: velocity modes instead
    {"adversarial", "0", {"lambda_speed"}},
    // The variational baselines: none of SUHMo's generator or GAN training options apply.
    {"variant", "actor", {"velocity_modes", "mean_reversion", "anchor_input", "output_space", "expression_modes", "expression_bound",
                          "scaled_steps", "lambda_speed", "burn_in"}},
    {"variant", "hitdvae", {"velocity_modes", "mean_reversion", "anchor_input", "output_space", "expression_modes", "expression_bound",
                            "scaled_steps", "lambda_speed", "burn_in"}},
};

/// Sets `key` in whichever configuration has it; false when neither does.
bool set_setting(ModelConfig& m, TrainConfig& t, const std::string& key, const std::string& value) {
  if (const auto* s = models::find_setting(ModelConfig::settings(), key)) {
    s->set(m, value);
    return true;
  }
  if (const auto* s = models::find_setting(TrainConfig::settings(), key)) {
    s->set(t, value);
    return true;
  }
  return false;
}

std::string setting_value(const ModelConfig& m, const TrainConfig& t, const std::string& key) {
  if (const auto* s = models::find_setting(ModelConfig::settings(), key)) return s->get(m);
  if (const auto* s = models::find_setting(TrainConfig::settings(), key)) return s->get(t);
  throw std::logic_error("no setting '" + key + "'");
}

void apply_preset(const std::string& name, ModelConfig& m, TrainConfig& t) {
  for (const Preset& p : presets())
    if (name == p.name) {
      for (const auto& [key, value] : p.values)
        if (!set_setting(m, t, key, value)) throw std::logic_error(std::string("preset ") + p.name + ": no setting '" + key + "'");
      return;
    }
  std::string names;
  for (const Preset& p : presets()) names += (names.empty() ? "'" : " or '") + std::string(p.name) + "'";
  throw UsageError("--preset must be " + names + ", got '" + name + "'");
}

/// "; cpu preset: 64" for the help of a setting that presets change.
std::string preset_note(const std::string& key) {
  std::string note;
  for (const Preset& p : presets())
    for (const auto& [k, value] : p.values)
      if (key == k) note += std::string("; ") + p.name + " preset: " + value;
  return note;
}

std::string format_duration(double seconds) {
  int s = static_cast<int>(seconds + 0.5);
  char buf[32];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%dh%02dm", s / 3600, s / 60 % 60);
  else
    std::snprintf(buf, sizeof buf, "%dm%02ds", s / 60, s % 60);
  return buf;
}

const char* kCsvHeader =
    "iteration,observed,burn_in,d_loss,d_frame,d_marginal,d_joint,g_loss,g_adversarial,g_l2,g_reconstruction,g_speed,g_grad_norm,d_grad_norm,seconds\n";
/// The variational baselines' log: loss = reconstruction + kl_weight * kl (models/vae_trainer.hpp).
const char* kVaeCsvHeader = "iteration,loss,reconstruction,kl,grad_norm,seconds\n";

const char* csv_header(const ModelConfig& m) { return models::is_variational(m.variant) ? kVaeCsvHeader : kCsvHeader; }

std::string csv_row(const ModelConfig& m, const models::StepStats& s, double seconds) {
  char buf[512];
  if (models::is_variational(m.variant)) {
    std::snprintf(buf, sizeof buf, "%lld,%.9g,%.9g,%.9g,%.9g,%.3f\n", static_cast<long long>(s.iteration), s.g_loss, s.g_reconstruction,
                  s.kl, s.g_grad_norm, seconds);
    return buf;
  }
  std::snprintf(buf, sizeof buf, "%lld,%d,%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.3f\n",
                static_cast<long long>(s.iteration), s.observed, s.burn_in, s.d_loss, s.d_frame, s.d_marginal, s.d_joint, s.g_loss,
                s.g_adversarial, s.g_l2, s.g_reconstruction, s.g_speed, s.g_grad_norm, s.d_grad_norm, seconds);
  return buf;
}

/// On resume the CSV keeps exactly the rows up to the checkpoint's iteration, so a resumed log
/// equals an uninterrupted one. A run killed (SIGKILL, power loss) after its last checkpoint can
/// leave further rows and a half-written last line; a line without its '\n' is dropped, since
/// its leading digits are not the iteration it was ("1" of "13,...").
void truncate_csv(const std::string& path, std::int64_t iteration, const char* header_line) {
  std::ifstream in(path);
  std::ostringstream kept;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (in.eof()) break;  // no '\n' after this line: cut short by a kill
    if (header) {
      kept << line << "\n";
      header = false;
      continue;
    }
    if (std::atoll(line.c_str()) <= iteration) kept << line << "\n";
  }
  if (header) kept << header_line;
  io::write_file_atomic(path, kept.str());
}

/// The log must be on disk before a checkpoint that claims its rows: a failed write (disk full)
/// stops the run with the previous checkpoint, which matches what the log holds.
void flush_csv(std::ofstream& csv, const std::string& run, std::int64_t last_saved) {
  csv.flush();
  if (!csv)
    throw std::runtime_error("cannot append to " + losses_path(run) + " (disk full?); stopped, the last checkpoint (iteration " +
                             std::to_string(last_saved) + ") is kept in " + checkpoint_path(run));
}

/// The trainer's checkpoint with the run's data records (apps/run_data.hpp).
nn::Checkpoint run_checkpoint(const models::ModelTrainer& trainer, const RunData& data) {
  nn::Checkpoint c = trainer.checkpoint();
  record_run_data(c, data);
  return c;
}

/// Everything `suhmo train` was asked to do.
struct TrainRun {
  std::string dir;
  bool resume = false;
  ModelConfig model;
  TrainConfig train;
  RunDataRequest data_request;
  RunData data;
  std::unique_ptr<nn::Checkpoint> resumed;  ///< the checkpoint resumed from
  SnapshotScorer scorer;                    ///< empty: snapshots are not scored
  long long checkpoint_every = 200;
  double time_budget = 0;
  bool quiet = false;
};

cxxopts::Options train_options(const char* program) {
  cxxopts::Options opts(program, "Train SUHMo. Without --data, trains on the real dataset bundled with suhmo (datasets/landmarks).");
  std::string preset_help = "values for many settings, overridden by their flags:";
  for (const Preset& p : presets()) preset_help += std::string(" ") + p.name + " = " + p.purpose + ",";
  preset_help.pop_back();
  // clang-format off
  opts.add_options()
    ("data", "dataset folder (.npy tracks + optional manifest.csv), or 'synthetic' for the built-in synthetic data (written into "
             "RUNDIR/synth-data); default: on --resume the run's own, else the bundled real data, here " + describe_default_data(),
     cxxopts::value<std::string>())
    ("split", "manifest split to train on", cxxopts::value<std::string>()->default_value("train"))
    ("out", "run directory (checkpoint.bin, losses.csv)", cxxopts::value<std::string>())
    ("resume", "continue the run in --out from its checkpoint (only --iters and --keep-every may change)")
    ("preset", preset_help, cxxopts::value<std::string>()->default_value("cpu"))
    ("threads", "OpenMP threads (0 = OMP_NUM_THREADS or all cores)", cxxopts::value<int>()->default_value("0"))
    ("checkpoint-every", "iterations between checkpoints", cxxopts::value<long long>()->default_value("200"))
    ("time-budget", "stop (with a checkpoint) after this many seconds of training", cxxopts::value<double>()->default_value("0"))
    ("quiet", "no progress lines")
    ("h,help", "show this help");
  // clang-format on
  add_setting_options(opts, "Model", ModelConfig::settings(), preset_note);
  add_setting_options(opts, "Training", TrainConfig::settings(), preset_note);
  return opts;
}

/// The configuration of a resumed run: its checkpoint's.
void read_checkpoint_configuration(TrainRun& run) {
  const std::string path = checkpoint_path(run.dir);
  if (!fs::exists(path)) throw std::runtime_error(path + ": nothing to resume (no checkpoint)");
  run.resumed = std::make_unique<nn::Checkpoint>(nn::load_checkpoint(path));
  const nn::Checkpoint& c = *run.resumed;
  if (c.kind != models::kCheckpointKind) throw nn::CheckpointError(path + ": not a SUHMo checkpoint (kind '" + c.kind + "')");
  auto it = c.extra.find("train_config");
  if (it == c.extra.end()) throw nn::CheckpointError(path + ": no training configuration");
  try {
    run.model = ModelConfig::parse(c.config);
    run.train = TrainConfig::parse(it->second);
  } catch (const std::invalid_argument& e) {
    throw nn::CheckpointError(path + ": " + e.what());
  }
}

/// The configuration of a new run: the preset, then the flags, then the baseline resets.
void configure_new_run(const cxxopts::ParseResult& a, TrainRun& run) {
  if (fs::exists(checkpoint_path(run.dir)))
    throw UsageError(run.dir + " already holds a run (checkpoint.bin); use --resume to continue it or another --out");
  apply_preset(a["preset"].as<std::string>(), run.model, run.train);
  copy_setting_flags(a, ModelConfig::settings(), run.model, false);
  copy_setting_flags(a, TrainConfig::settings(), run.train, false);
  const ModelConfig defaults_m;
  const TrainConfig defaults_t;
  for (const BaselineReset& r : kBaselineResets)
    if (setting_value(run.model, run.train, r.key) == r.value)
      for (const char* key : r.resets)
        if (!flag_given(a, key)) set_setting(run.model, run.train, key, setting_value(defaults_m, defaults_t, key));
}

TrainRun configure(const cxxopts::ParseResult& a) {
  if (!a.count("out")) throw UsageError("--out RUNDIR is required");
  TrainRun run;
  run.dir = a["out"].as<std::string>();
  run.resume = a.count("resume") > 0;
  set_threads(a["threads"].as<int>());
  if (run.resume) {
    if (a.count("preset")) throw UsageError("--preset cannot change on --resume (the run's configuration is in its checkpoint)");
    read_checkpoint_configuration(run);
    copy_setting_flags(a, ModelConfig::settings(), run.model, true);
    copy_setting_flags(a, TrainConfig::settings(), run.train, true);
  } else {
    configure_new_run(a, run);
  }
  try {
    run.model.validate();
    run.train.validate();
    if (models::is_variational(run.model.variant)) models::validate_for_vae(run.train);
  } catch (const models::SettingError& e) {
    throw usage_error(e);
  }
  run.checkpoint_every = a["checkpoint-every"].as<long long>();
  require_range<long long>("checkpoint-every", run.checkpoint_every, 1, 1000000000);
  run.time_budget = a["time-budget"].as<double>();
  if (run.time_budget < 0) throw UsageError("--time-budget must be >= 0");
  run.quiet = a.count("quiet") > 0;
  run.data_request.split = a["split"].as<std::string>();
  if (a.count("data")) run.data_request.data = a["data"].as<std::string>();
  if (flag_given(a, "validation_share")) run.data_request.validation_share = run.train.validation_share;
  run.data_request.default_share = run.train.validation_share;
  // The data before the run directory: a bad --data or validation split leaves nothing behind.
  if (run.resume) {
    run.data = prepare_resumed_run_data(run.data_request, run.dir, *run.resumed);
  } else {
    run.data = prepare_new_run_data(run.data_request, run.dir);
    run.train.validation_share = run.data.validation_share;  // the share applied, as the run's config states it
  }
  if (run.train.keep_every > 0 && !run.data.validation.empty()) {
    try {
      run.scorer = make_snapshot_scorer(run.data);
    } catch (const std::exception& e) {
      throw std::runtime_error("validation split of " + run.data.dir + " (" + data::join_identities(run.data.validation_identities) +
                               "): " + e.what());
    }
  }
  return run;
}

/// The trainer, from the run's checkpoint (CSV cut back to it) or fresh (a new CSV and an
/// iteration-0 checkpoint, so a run directory always holds a loadable checkpoint).
std::unique_ptr<models::ModelTrainer> open_or_resume(TrainRun& run) {
  fs::create_directories(run.dir);
  std::unique_ptr<models::ModelTrainer> trainer = models::make_trainer(run.model, run.train, run.data.train);
  if (run.resume) {
    trainer->restore(*run.resumed);
    run.resumed.reset();
    truncate_csv(losses_path(run.dir), trainer->iteration(), csv_header(run.model));
    std::printf("resuming %s at iteration %lld of %lld\n", run.dir.c_str(), static_cast<long long>(trainer->iteration()),
                static_cast<long long>(run.train.iters));
  } else {
    io::write_file_atomic(losses_path(run.dir), csv_header(run.model));
    nn::save_checkpoint(checkpoint_path(run.dir), run_checkpoint(*trainer, run.data));
  }
  const ModelConfig& m = run.model;
  if (models::is_variational(m.variant))
    std::printf("training the %s baseline (VAE, latent %d, kl weight %g), embed %d, batch %d, %lld iterations, data %s [%s] (%s)\n",
                models::to_string(m.variant), m.latent, m.kl_weight, m.embed, run.train.batch, static_cast<long long>(run.train.iters),
                run.data.dir.c_str(), run.data_request.split.c_str(), run.data.origin.c_str());
  else
    std::printf("training %s SUHMo (%s%s%s%s), hidden %d, batch %d, %lld iterations, data %s [%s] (%s)\n", models::to_string(m.variant),
              m.adversarial ? "GAN" : "L2-only", m.delta ? ", delta-based" : "", m.joint_d ? "" : ", one-sample D",
              m.pair_g ? "" : ", one-sample G", m.hidden, run.train.batch, static_cast<long long>(run.train.iters),
              run.data.dir.c_str(), run.data_request.split.c_str(), run.data.origin.c_str());
  if (!run.data.validation_identities.empty())
    std::printf("validation split: %zu of the identities (%s), %zu tracks, held out of training\n", run.data.validation_identities.size(),
                data::join_identities(run.data.validation_identities).c_str(), run.data.validation.size());
  return trainer;
}

/// The snapshot scorer, when the run keeps snapshots and has a validation split.
std::unique_ptr<SnapshotSelection> open_selection(const TrainRun& run, const models::ModelTrainer& trainer) {
  if (run.train.keep_every <= 0) return nullptr;
  if (!run.scorer) {
    std::printf("snapshots are kept but not scored: the run has no validation split\n");
    return nullptr;
  }
  return std::make_unique<SnapshotSelection>(run.dir, run.scorer, trainer.iteration());
}

/// GAN quality moves up and down during training: snapshots let the run select the one that
/// scores best on held-out identities, not just the last one taken.
void keep_snapshot(const TrainRun& run, models::ModelTrainer& trainer, SnapshotSelection* selection) {
  const std::string dir = snapshot_path(run.dir, trainer.iteration());
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create " + dir + ": " + ec.message());
  nn::save_checkpoint(checkpoint_path(dir), run_checkpoint(trainer, run.data));
  if (selection) selection->score(trainer, trainer.iteration(), run.quiet);
}

/// How the training loop ended.
struct LoopEnd {
  enum class Reason { Done, NonFinite, Signal, TimeBudget } reason = Reason::Done;
  models::StepStats last;       ///< the step that ended it (NonFinite)
  std::int64_t last_saved = 0;  ///< iteration of the checkpoint on disk
  double seconds = 0;
};

LoopEnd train_loop(const TrainRun& run, models::ModelTrainer& trainer) {
  const std::unique_ptr<SnapshotSelection> selection = open_selection(run, trainer);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  std::ofstream csv(losses_path(run.dir), std::ios::app);
  if (!csv) throw std::runtime_error("cannot open " + losses_path(run.dir) + " for appending");
  const bool tty = isatty(fileno(stdout));
  const std::int64_t iters = run.train.iters, keep_every = run.train.keep_every;
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  const std::int64_t first = trainer.iteration();
  LoopEnd end;
  end.last_saved = first;
  while (trainer.iteration() < iters) {
    models::StepStats s = trainer.step();
    if (!s.finite()) {
      end.reason = LoopEnd::Reason::NonFinite;
      end.last = s;
      break;
    }
    csv << csv_row(run.model, s, elapsed());
    const std::int64_t done = trainer.iteration() - first;
    const bool last = trainer.iteration() == iters;
    // The snapshot (and its score) before the checkpoint: a run resumed from a checkpoint has
    // every snapshot up to it, and replays the later ones.
    if (keep_every > 0 && trainer.iteration() % keep_every == 0) keep_snapshot(run, trainer, selection.get());
    if (trainer.iteration() % run.checkpoint_every == 0 || last) {
      flush_csv(csv, run.dir, end.last_saved);
      nn::save_checkpoint(checkpoint_path(run.dir), run_checkpoint(trainer, run.data));
      end.last_saved = trainer.iteration();
    }
    if (!run.quiet && (tty ? done % 10 == 0 : done % 100 == 0 || last)) {
      double rate = static_cast<double>(done) / std::max(elapsed(), 1e-9);
      const std::string eta = format_duration(static_cast<double>(iters - trainer.iteration()) / std::max(rate, 1e-9));
      if (models::is_variational(run.model.variant))
        std::printf("%s iter %lld/%lld  %.2f it/s  ETA %s  loss %.5f (reconstruction %.5f kl %.3f)%s", tty ? "\r" : "",
                    static_cast<long long>(trainer.iteration()), static_cast<long long>(iters), rate, eta.c_str(), s.g_loss,
                    s.g_reconstruction, s.kl, tty ? "" : "\n");
      else
        std::printf("%s iter %lld/%lld  %.2f it/s  ETA %s  D %.3f (frame %.3f marg %.3f joint %.3f)  G %.4f (adv %.3f l2 %.5f)%s",
                    tty ? "\r" : "", static_cast<long long>(trainer.iteration()), static_cast<long long>(iters), rate, eta.c_str(),
                    s.d_loss, s.d_frame, s.d_marginal, s.d_joint, s.g_loss, s.g_adversarial, s.g_l2, tty ? "" : "\n");
      std::fflush(stdout);
    }
    if (g_stop_signal != 0 || (run.time_budget > 0 && elapsed() >= run.time_budget)) {
      flush_csv(csv, run.dir, end.last_saved);
      nn::save_checkpoint(checkpoint_path(run.dir), run_checkpoint(trainer, run.data));
      end.last_saved = trainer.iteration();
      end.reason = g_stop_signal != 0 ? LoopEnd::Reason::Signal : LoopEnd::Reason::TimeBudget;
      break;
    }
  }
  end.seconds = elapsed();
  return end;
}

/// The closing line and the exit code: 0 when done or out of time, 1 on a non-finite loss,
/// 128 + the signal when stopped by one.
int report(const char* program, const TrainRun& run, const models::ModelTrainer& trainer, const LoopEnd& end) {
  switch (end.reason) {
    case LoopEnd::Reason::NonFinite:
      std::fprintf(stderr, "%s: error: non-finite loss at iteration %lld (D %g, G %g); stopped, the last good checkpoint "
                   "(iteration %lld) is kept in %s\n", program, static_cast<long long>(end.last.iteration), end.last.d_loss,
                   end.last.g_loss, static_cast<long long>(end.last_saved), checkpoint_path(run.dir).c_str());
      return 1;
    case LoopEnd::Reason::Signal:
    case LoopEnd::Reason::TimeBudget: {
      const bool signalled = end.reason == LoopEnd::Reason::Signal;
      std::printf("\n%s at iteration %lld; checkpoint saved in %s (continue with --resume)\n",
                  signalled ? "interrupted" : "time budget reached", static_cast<long long>(trainer.iteration()), run.dir.c_str());
      return signalled ? 128 + g_stop_signal : 0;
    }
    case LoopEnd::Reason::Done: break;
  }
  const bool tty = isatty(fileno(stdout));
  std::printf("%sdone: %lld iterations in %s; model in %s\n", tty && !run.quiet ? "\n" : "",
              static_cast<long long>(trainer.iteration()), format_duration(end.seconds).c_str(), run.dir.c_str());
  return 0;
}

int run_train(int argc, char** argv) {
  cxxopts::Options opts = train_options(argv[0]);
  auto a = parse_strict(opts, argc, argv);
  if (a.count("help")) {
    std::printf("%s\n", opts.help().c_str());
    return 0;
  }
  TrainRun run = configure(a);
  std::unique_ptr<models::ModelTrainer> trainer = open_or_resume(run);
  const LoopEnd end = train_loop(run, *trainer);
  return report(argv[0], run, *trainer, end);
}

}  // namespace

SUHMO_COMMAND("train", "train SUHMo (or a baseline/ablation) into a run directory", run_train);

}  // namespace suhmo::cli
