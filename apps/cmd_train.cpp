// suhmo train: trains SUHMo (either variant, or a baseline/ablation) into a run directory, with
// progress on the terminal, a CSV of every loss, atomic checkpoints, --resume, and a clean stop
// on SIGINT/SIGTERM/SIGHUP (checkpoint saved) or on a non-finite loss (last good checkpoint
// kept). The run directory is locked (io/dir_lock.hpp) while a trainer writes it.
// The model and training settings and their flags come from the tables in models/ (see
// models/model_settings.inc); this file adds the flags that drive a run and the presets.
//
// Under mpirun or srun (a build with SUHMO_MPI) the processes train one model data-parallel
// (models/data_parallel.hpp, dist/): rank 0 configures the run as a single process would and
// alone writes to the run directory; the others start from rank 0's starting checkpoint, check
// that they run the same binary, command line and data, and follow.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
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
#include "dist/process_group.hpp"
#include "io/atomic_file.hpp"
#include "io/dir_lock.hpp"
#include "io/memory.hpp"
#include "models/model_trainer.hpp"
#include "models/trainer.hpp"
#include "models/vae_trainer.hpp"

namespace suhmo::cli {
namespace {

namespace fs = std::filesystem;
using models::ModelConfig;
using models::TrainConfig;

std::atomic<int> g_stop_signal{0};

/// What rank 0 of a data-parallel run says when a signal arrives: under mpirun that is how a dead
/// rank ends the job (mpirun names it and sends SIGTERM, then SIGKILL, to the rest). A rank
/// waiting for a dead one would wait forever, so it exits at once; the last complete checkpoint
/// is on disk. A rank that is computing goes on to the next agreement on stopping and saves a
/// checkpoint there, if it gets that far. Two buffers, so the handler never reads one being
/// rewritten.
struct SignalNotice {
  char text[2][1024] = {};
  std::atomic<int> current{0};
  void set(const std::string& message) {
    const int next = 1 - current.load();
    std::snprintf(text[next], sizeof text[next], "%s\n", message.c_str());
    current.store(next);
  }
};
SignalNotice g_signal_notice;

extern "C" void on_stop_signal(int sig) {
  const char* text = g_signal_notice.text[g_signal_notice.current.load()];
  if (text[0] != '\0' && g_stop_signal == 0) {
    ssize_t ignored = write(STDERR_FILENO, text, std::strlen(text));
    (void)ignored;
  }
  if (dist::ProcessGroup::waiting()) _exit(128 + sig);
  g_stop_signal = sig;
}

/// A preset value for one variant only, in place of the preset's value for the others.
struct VariantValue {
  const char* variant;
  const char* key;
  const char* value;
};

/// A preset: values for settings of either configuration, applied before the flags (which
/// override them), and values for one variant, applied after the flags (which name the variant)
/// unless their own flag is given. docs/training.md has the measurements behind the cpu preset.
struct Preset {
  const char* name;
  const char* purpose;
  std::vector<std::pair<const char*, const char*>> values;
  std::vector<VariantValue> variant_values = {};
};

const std::vector<Preset>& presets() {
  static const std::vector<Preset> list{
      {"cpu",
       "sized so that 2 cores train a model that moves like the data in about half an hour",
       {{"hidden", "64"}, {"embed", "64"}, {"embed_d", "32"}, {"d_variant", "rnn"}, {"anchor_input", "1"},
        {"output_space", "pose_expression"}, {"expression_modes", "8"}, {"expression_bound", "1"}, {"bounded_state", "1"}, {"scaled_steps", "1"},
        {"velocity_modes", "24"},
        {"mean_reversion", "0.05"}, {"batch", "16"}, {"lr_g", "5e-4"}, {"lr_d", "2e-4"}, {"iters", "6000"}, {"burn_in", "360"},
        {"lambda_speed", "3"}, {"lambda_offset", "10"}, {"noise_dim", "16"}, {"lambda_spread", "3"}, {"keep_every", "500"}},
       // Measured on the validation split: the Transformer at weight 3 moves too fast (median speed ratio 1.23);
       // its snapshots swing in pace, and a short weight average of G selects better ones. The RNN leaves a
       // rare face a little and is selected better with room towards its expected shape and the mean shape;
       // with the same rooms the Transformer moves every face less alike (collapse across references) and
       // keeps snapshots with a lower KMD_40 (docs/training.md).
       {{"transformer", "lambda_spread", "1"}, {"transformer", "ema_decay", "0.99"}, {"rnn", "expected_shape_reversion", "1"},
        {"rnn", "reversion_room", "1"}, {"rnn", "return_room", "1"}, {"transformer", "expected_shape_reversion", "1"},
        {"transformer", "reversion_room", "1"}, {"transformer", "return_room", "1"}}},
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
/// not apply to it; the L2-only baseline is the L2 term alone, without moment matching, the offset and spread terms
/// or a noise input (the L2 term asks nothing of the noise); the
/// paper's landmark output (--output-space landmarks) has no pose + expression settings.
struct BaselineReset {
  const char* key;
  const char* value;
  std::vector<const char*> resets;
};
const std::vector<BaselineReset> kBaselineResets{
    {"delta", "1",
     {"velocity_modes", "mean_reversion", "output_space", "expression_modes", "expression_bound", "scaled_steps", "bounded_state", "expression_range", "expected_shape_reversion", "reversion_room", "return_room"}},
    {"output_space", "pose_expression", {"velocity_modes"}},  // it replaces the velocity
    // the paper's output: velocity modes instead
    {"output_space", "landmarks", {"expression_modes", "expression_bound", "scaled_steps", "bounded_state", "expression_range", "expected_shape_reversion", "reversion_room", "return_room"}},
    {"adversarial", "0", {"lambda_speed", "lambda_offset", "lambda_travel", "lambda_spread", "noise_dim"}},
    // The rooms need the expected shape and the bounded state (and the room to the mean shape
    // the reversion room): turning one off turns off what rests on it, unless that is asked for too.
    {"expected_shape_reversion", "0", {"reversion_room", "return_room"}},
    {"bounded_state", "0", {"reversion_room", "return_room"}},
    {"reversion_room", "0", {"return_room"}},
    // The variational baselines: none of SUHMo's generator or GAN training options apply.
    {"variant", "actor", {"velocity_modes", "mean_reversion", "anchor_input", "output_space", "expression_modes", "expression_bound",
                          "scaled_steps", "bounded_state", "expression_range", "expected_shape_reversion", "reversion_room", "return_room", "lambda_speed", "lambda_offset", "lambda_travel", "lambda_spread", "noise_dim", "burn_in"}},
    {"variant", "hitdvae", {"velocity_modes", "mean_reversion", "anchor_input", "output_space", "expression_modes", "expression_bound",
                            "scaled_steps", "bounded_state", "expression_range", "expected_shape_reversion", "reversion_room", "return_room", "lambda_speed", "lambda_offset", "lambda_travel", "lambda_spread", "noise_dim", "burn_in"}},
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

const Preset& find_preset(const std::string& name) {
  for (const Preset& p : presets())
    if (name == p.name) return p;
  std::string names;
  for (const Preset& p : presets()) names += (names.empty() ? "'" : " or '") + std::string(p.name) + "'";
  throw UsageError("--preset must be " + names + ", got '" + name + "'");
}

void set_preset_value(const Preset& p, ModelConfig& m, TrainConfig& t, const char* key, const char* value) {
  if (!set_setting(m, t, key, value)) throw std::logic_error(std::string("preset ") + p.name + ": no setting '" + key + "'");
}

/// The preset's values for every variant (its variant values come after the flags).
void apply_preset(const Preset& p, ModelConfig& m, TrainConfig& t) {
  for (const auto& [key, value] : p.values) set_preset_value(p, m, t, key, value);
}

/// "; cpu preset: 64" for the help of a setting that presets change.
std::string preset_note(const std::string& key) {
  std::string note;
  for (const Preset& p : presets()) {
    for (const auto& [k, value] : p.values)
      if (key == k) note += std::string("; ") + p.name + " preset: " + value;
    for (const VariantValue& v : p.variant_values)
      if (key == v.key) note += std::string(" (") + v.variant + ": " + v.value + ")";
  }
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

/// Upper estimate of the memory a training run holds at once: the tape of one step (every value
/// and gradient of G's rollout and the discriminators' passes, linear in batch x sequence
/// length x width) and the parameters with their gradients and Adam moments (quadratic in the
/// width). Constants fitted to the peak RSS of `train --iters 2 --threads 1` on the cpu preset
/// (hidden 16/256/64 at batch 4/64/256: 55/811/694 MB), plus a quarter as margin.
std::uint64_t training_memory_estimate(const ModelConfig& m, const TrainConfig& t) {
  const double width = std::max({m.hidden, m.variant != models::Variant::Rnn ? m.embed : 0, m.embed_d});
  const double steps = 2.0 + m.max_observed + t.burn_in + m.pred_len;
  const double bytes = 64e6 + 2800.0 * width * width + 90.0 * t.batch * steps * width;
  return static_cast<std::uint64_t>(1.25 * bytes);
}

/// Everything `suhmo train` was asked to do.
struct TrainRun {
  std::string dir;
  std::unique_ptr<io::DirectoryLock> lock;  ///< held from before the run is read until the process ends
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
    ("resume", "continue the run in --out from its checkpoint, on the data it records (only --iters and --keep-every may change)")
    ("resume-on-other-data", "with --resume: continue on the --data given although it is not the run's dataset, or on the "
                             "run's dataset although it changed since the checkpoint (the run records that data from then on)")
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
  auto it = c.extra.find(models::kTrainConfigKey);
  if (it == c.extra.end()) throw nn::CheckpointError(path + ": no training configuration");
  try {
    run.model = ModelConfig::parse(c.config);
    run.train = TrainConfig::parse(it->second);
    // Checked here, before any flag changes them: a bad value is the checkpoint's, not a flag's.
    run.model.validate();
    run.train.validate();
  } catch (const std::invalid_argument& e) {
    throw nn::CheckpointError(path + ": its configuration: " + e.what());
  }
}

/// The configuration of a new run: the preset, then the flags, then the baseline resets.
void configure_new_run(const cxxopts::ParseResult& a, TrainRun& run) {
  if (fs::exists(checkpoint_path(run.dir)))
    throw UsageError(run.dir + " already holds a run (checkpoint.bin); use --resume to continue it or another --out");
  const Preset& preset = find_preset(a["preset"].as<std::string>());
  apply_preset(preset, run.model, run.train);
  copy_setting_flags(a, ModelConfig::settings(), run.model, false);
  copy_setting_flags(a, TrainConfig::settings(), run.train, false);
  for (const VariantValue& v : preset.variant_values)
    if (setting_value(run.model, run.train, "variant") == v.variant && !flag_given(a, v.key))
      set_preset_value(preset, run.model, run.train, v.key, v.value);
  const ModelConfig defaults_m;
  const TrainConfig defaults_t;
  for (const BaselineReset& r : kBaselineResets)
    if (setting_value(run.model, run.train, r.key) == r.value)
      for (const char* key : r.resets)
        if (!flag_given(a, key)) set_setting(run.model, run.train, key, setting_value(defaults_m, defaults_t, key));
}

/// `ranks`: the processes of a data-parallel run, among which the batch is shared out.
TrainRun configure(const cxxopts::ParseResult& a, int ranks) {
  if (!a.count("out")) throw UsageError("--out RUNDIR is required");
  TrainRun run;
  run.dir = a["out"].as<std::string>();
  run.resume = a.count("resume") > 0;
  if (a.count("resume-on-other-data") && !run.resume) throw UsageError("--resume-on-other-data needs --resume");
  set_threads(a["threads"].as<int>());
  // Locked before the run is read, so a second trainer is told who holds it, not half a story.
  if (fs::is_directory(run.dir)) run.lock = std::make_unique<io::DirectoryLock>(run.dir);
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
    if (models::is_variational(run.model.variant))
      models::validate_for_vae(run.train);
    else
      models::validate_for_gan(run.model, run.train);
  } catch (const models::SettingError& e) {
    throw usage_error(e);
  }
  // The VAE trainer has no gradient averaging: a baseline is trained by one process.
  if (ranks > 1 && models::is_variational(run.model.variant))
    throw UsageError(std::string("--variant ") + models::to_string(run.model.variant) + " trains in one process only, not on " +
                     std::to_string(ranks) + " ranks (data-parallel training is SUHMo's): run it without mpirun or with -np 1");
  if (ranks > 1) {
    try {
      models::batch_share(run.train.batch, 0, ranks);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--batch: ") + e.what());
    }
  }
  // Before the data is read and anything is written: a step that cannot fit is refused now,
  // not with std::bad_alloc after the iteration-0 checkpoint.
  io::require_memory(training_memory_estimate(run.model, run.train),
                     "a training step of --batch " + std::to_string(run.train.batch) + " at --hidden " + std::to_string(run.model.hidden));
  run.checkpoint_every = a["checkpoint-every"].as<long long>();
  require_range<long long>("checkpoint-every", run.checkpoint_every, 1, 1000000000);
  run.time_budget = a["time-budget"].as<double>();
  if (run.time_budget < 0) throw UsageError("--time-budget must be >= 0");
  run.quiet = a.count("quiet") > 0;
  run.data_request.split = a["split"].as<std::string>();
  if (a.count("data")) run.data_request.data = a["data"].as<std::string>();
  run.data_request.allow_other_data = a.count("resume-on-other-data") > 0;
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
      run.scorer = make_snapshot_scorer(run.data, run_scorer_options(run.train));
    } catch (const std::exception& e) {
      throw std::runtime_error("validation split of " + run.data.dir + " (" + data::join_identities(run.data.validation_identities) +
                               "): " + e.what());
    }
  }
  return run;
}

/// The trainer, from the run's checkpoint (CSV cut back to it) or fresh (a new CSV and an
/// iteration-0 checkpoint, so a run directory always holds a loadable checkpoint).
std::unique_ptr<models::ModelTrainer> open_or_resume(TrainRun& run, models::DataParallel* parallel) {
  if (!run.lock) {
    fs::create_directories(run.dir);
    run.lock = std::make_unique<io::DirectoryLock>(run.dir);
    // Another trainer may have started a run here since configure() looked.
    if (fs::exists(checkpoint_path(run.dir)))
      throw UsageError(run.dir + " already holds a run (checkpoint.bin); use --resume to continue it or another --out");
  }
  std::unique_ptr<models::ModelTrainer> trainer = models::make_trainer(run.model, run.train, run.data.train, parallel);
  if (run.resume) {
    try {
      trainer->restore(*run.resumed);
    } catch (const nn::CheckpointError& e) {
      throw nn::CheckpointError(checkpoint_path(run.dir) + ": " + e.what());
    }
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
  if (parallel && !models::is_variational(m.variant))  // a baseline trains as one process (make_trainer)
    std::printf("data-parallel on %d ranks: %d sequences each per step\n", parallel->size(), run.train.batch / parallel->size());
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
  return std::make_unique<SnapshotSelection>(run.dir, run.scorer, trainer.iteration(), run.data.validation);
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

/// Rank 0's SignalNotice, with the checkpoint on disk.
void set_signal_notice(const TrainRun& run, std::int64_t last_saved) {
  g_signal_notice.set("suhmo train: rank 0 was stopped by a signal: under mpirun this means that a rank died or was killed "
                      "(mpirun names it) or that the job was cancelled; the last complete checkpoint (iteration " +
                      std::to_string(last_saved) + ") is kept in " + checkpoint_path(run.dir) +
                      "; continue with --resume, on any number of ranks");
}

/// The loop of every rank; only the root (rank 0, or the single process) writes.
LoopEnd train_loop(const TrainRun& run, models::ModelTrainer& trainer, dist::ProcessGroup& group) {
  const bool root = group.root();
  const std::unique_ptr<SnapshotSelection> selection = root ? open_selection(run, trainer) : nullptr;
  // A closed terminal or ssh session (SIGHUP) stops the run like Ctrl-C: saved, resumable.
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) std::signal(sig, on_stop_signal);
  std::ofstream csv;
  if (root) {
    csv.open(losses_path(run.dir), std::ios::app);
    if (!csv) throw std::runtime_error("cannot open " + losses_path(run.dir) + " for appending");
  }
  const bool tty = isatty(fileno(stdout));
  const std::int64_t iters = run.train.iters, keep_every = run.train.keep_every;
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  const std::int64_t first = trainer.iteration();
  LoopEnd end;
  end.last_saved = first;
  auto save = [&] {
    flush_csv(csv, run.dir, end.last_saved);
    nn::save_checkpoint(checkpoint_path(run.dir), run_checkpoint(trainer, run.data));
    end.last_saved = trainer.iteration();
    if (root && group.size() > 1) set_signal_notice(run, end.last_saved);
  };
  if (root && group.size() > 1) set_signal_notice(run, end.last_saved);
  while (trainer.iteration() < iters) {
    // The statistics are averaged over the ranks, so all of them see the same non-finite loss.
    models::StepStats s = trainer.step();
    if (!s.finite()) {
      end.reason = LoopEnd::Reason::NonFinite;
      end.last = s;
      break;
    }
    const std::int64_t done = trainer.iteration() - first;
    const bool last = trainer.iteration() == iters;
    if (root) {
      csv << csv_row(run.model, s, elapsed());
      // The snapshot (and its score) before the checkpoint: a run resumed from a checkpoint has
      // every snapshot up to it, and replays the later ones.
      if (keep_every > 0 && trainer.iteration() % keep_every == 0) keep_snapshot(run, trainer, selection.get());
      if (trainer.iteration() % run.checkpoint_every == 0 || last) save();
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
    }
    // Every rank stops at the same iteration: on a signal to any of them (2), or on rank 0's clock (1).
    const bool out_of_time = root && run.time_budget > 0 && elapsed() >= run.time_budget;
    const int stop = group.largest(g_stop_signal != 0 ? 2 : out_of_time ? 1 : 0);
    if (stop > 0) {
      if (stop == 2 && g_stop_signal == 0) g_stop_signal = SIGTERM;  // another rank's signal
      if (root) save();
      end.reason = stop == 2 ? LoopEnd::Reason::Signal : LoopEnd::Reason::TimeBudget;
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

// ---- the ranks of a data-parallel run ------------------------------------------------------------
// The start goes in three steps, each ended by an agreement (every rank says whether it can go
// on; all go on or all stop), so that nothing is written before every rank has been checked:
//   1. rank 0 sends its binary's identity and command line; the others compare theirs;
//   2. rank 0 configures the run (the data: its folder, fingerprint and validation split); the
//      others load the same folder and check its fingerprint;
//   3. rank 0 opens the run directory and sends the starting checkpoint; the others restore it.

/// True on every rank when every rank's `failure` is empty; prints this rank's failure.
bool all_ready(dist::ProcessGroup& group, const char* program, const std::string& failure) {
  if (!failure.empty()) std::fprintf(stderr, "%s: error: %s\n", program, failure.c_str());
  const bool ready = group.largest(failure.empty() ? 0 : 1) == 0;
  if (!ready && failure.empty() && group.root())
    std::fprintf(stderr, "%s: error: a rank refused to start (its message is above); nothing was trained\n", program);
  return ready;
}

std::string command_line(int argc, char** argv) {
  std::string line;
  for (int i = 1; i < argc; ++i) line += std::string(argv[i]) + '\n';
  return line;
}

/// Runs `step`, turning what it throws into a failure message (and an exit code).
template <class F>
std::string attempt(F&& step, int& code) {
  try {
    step();
    return "";
  } catch (const UsageError& e) {
    code = 2;
    return e.what();
  } catch (const std::exception& e) {
    code = 1;
    return e.what();
  }
}

/// The trainer of this rank, or null (after the messages) when the ranks do not all start.
std::unique_ptr<models::ModelTrainer> start_ranks(const cxxopts::ParseResult& a, int argc, char** argv, TrainRun& run,
                                             dist::ProcessGroup& group, int& code) {
  const std::string me = "rank " + std::to_string(group.rank());
  const std::string identity = dist::build_identity() + "\n" + command_line(argc, argv);
  // 1. the same program and arguments
  const std::string root_identity = group.broadcast(identity);
  std::string failure;
  if (!group.root() && root_identity != identity)
    failure = root_identity.substr(0, root_identity.find('\n')) != dist::build_identity()
                  ? me + " runs another program than rank 0 (" + dist::build_identity() + ", rank 0: " +
                        root_identity.substr(0, root_identity.find('\n')) + "): every node needs the same suhmo binary"
                  : me + " was started with other arguments than rank 0: every rank needs the same command line";
  if (!all_ready(group, argv[0], failure)) return nullptr;
  // 2. the same data
  std::string records;
  if (group.root()) {
    failure = attempt(
        [&] {
          run = configure(a, group.size());
          nn::Checkpoint c;
          record_run_data(c, run.data);
          records = nn::serialize_checkpoint(c);
        },
        code);
  }
  records = group.broadcast(records);
  if (!group.root() && !records.empty()) {
    failure = attempt(
        [&] {
          const nn::Checkpoint c = nn::parse_checkpoint(reinterpret_cast<const std::uint8_t*>(records.data()), records.size(),
                                                        "rank 0's data records");
          run.dir = a["out"].as<std::string>();
          run.data_request.split = a["split"].as<std::string>();
          if (a.count("data")) run.data_request.data = a["data"].as<std::string>();
          set_threads(a["threads"].as<int>());
          run.data = prepare_resumed_run_data(run.data_request, run.dir, c);
        },
        code);
    if (!failure.empty()) failure = me + ": " + failure;
  }
  if (!all_ready(group, argv[0], failure)) return nullptr;
  // 3. the same starting point
  std::unique_ptr<models::ModelTrainer> trainer;
  std::string start;
  if (group.root()) {
    failure = attempt(
        [&] {
          trainer = open_or_resume(run, &group);
          start = nn::serialize_checkpoint(run_checkpoint(*trainer, run.data));
        },
        code);
  }
  start = group.broadcast(start);
  if (!group.root() && !start.empty()) {
    failure = attempt(
        [&] {
          const nn::Checkpoint c = nn::parse_checkpoint(reinterpret_cast<const std::uint8_t*>(start.data()), start.size(),
                                                        "rank 0's starting checkpoint");
          run.model = ModelConfig::parse(c.config);
          run.train = TrainConfig::parse(c.extra.at(models::kTrainConfigKey));
          run.quiet = true;
          trainer = models::make_trainer(run.model, run.train, run.data.train, &group);
          trainer->restore(c);
        },
        code);
    if (!failure.empty()) failure = me + ": " + failure;
  }
  if (!all_ready(group, argv[0], failure)) return nullptr;
  return trainer;
}

int run_train(int argc, char** argv) {
  cxxopts::Options opts = train_options(argv[0]);
  auto a = parse_strict(opts, argc, argv);
  if (a.count("help")) {
    std::printf("%s\n", opts.help().c_str());
    return 0;
  }
  dist::ProcessGroup& group = dist::ProcessGroup::world();
  if (!group.launched()) {  // one process, as without MPI
    TrainRun run = configure(a, 1);
    std::unique_ptr<models::ModelTrainer> trainer = open_or_resume(run, nullptr);
    const LoopEnd end = train_loop(run, *trainer, group);
    return report(argv[0], run, *trainer, end);
  }
  TrainRun run;
  int code = 1;
  std::unique_ptr<models::ModelTrainer> trainer = start_ranks(a, argc, argv, run, group, code);
  if (!trainer) return code;
  try {
    const LoopEnd end = train_loop(run, *trainer, group);
    return group.root() ? report(argv[0], run, *trainer, end) : end.reason == LoopEnd::Reason::NonFinite ? 1 : 0;
  } catch (const std::exception& e) {
    // The others may be waiting for this rank in a collective call: end the whole job.
    std::fprintf(stderr, "%s: error: rank %d: %s\n", argv[0], group.rank(), e.what());
    std::fflush(stderr);
    group.abort(1);
  }
}

}  // namespace

SUHMO_COMMAND("train", "train SUHMo (or a baseline/ablation) into a run directory", run_train);

}  // namespace suhmo::cli
