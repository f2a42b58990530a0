// suhmo train: trains SUHMo (either variant, or a baseline/ablation) into a run directory, with
// progress on the terminal, a CSV of every loss, atomic checkpoints, --resume, and a clean stop
// on SIGINT/SIGTERM (checkpoint saved) or on a non-finite loss (last good checkpoint kept).
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "apps/run_dir.hpp"
#include "data/atomic_file.hpp"
#include "data/dataset.hpp"
#include "data/synth.hpp"
#include "models/trainer.hpp"

namespace suhmo::cli {
namespace {

namespace fs = std::filesystem;
using models::ModelConfig;
using models::TrainConfig;

std::atomic<int> g_stop_signal{0};
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

/// The two presets. `paper` is the paper's setting (§4.1); `cpu` is sized so that 2 cores train
/// a model that moves like the data in about half an hour (see docs/training.md).
void apply_preset(const std::string& preset, ModelConfig& m, TrainConfig& t) {
  if (preset == "paper") {
    m.hidden = 1024;
    m.embed = 1024;
    m.embed_d = 128;
    t.batch = 120;
    t.lr_g = 2e-5;
    t.lr_d = 1e-5;
    t.lr_step = 60000;
    t.lr_gamma = 0.1;
    t.iters = 90000;
  } else if (preset == "cpu") {
    // Measured (docs/training.md): at hidden 128 / batch 32, 400 iterations left faces that
    // grow 30x over 400 frames; hidden 64 / batch 16 at 2.5x the learning rates reached a face
    // that keeps its size (0.4-1.6x) and moves at the data's speed by 3000 iterations. The
    // anchor input and the burn-in cut the 400-frame drift of both variants (RNN: 20x -> 5x;
    // Transformer: 2.3x -> 1.16x) without slowing the motion down; 24 velocity modes keep the
    // face's shape for 400 frames (without them it degrades within 20-40), at the price of
    // motion 4x slower than the data's. Velocity moment matching (weight 3) brings the speed back
    // to the data's, and mean reversion 0.01 stops the slow zoom it otherwise brings (2026-12-16).
    m.hidden = 64;
    m.anchor_input = true;
    m.velocity_modes = 24;
    t.burn_in = 360;
    m.embed = 64;
    m.embed_d = 32;
    t.batch = 16;
    t.lr_g = 5e-4;
    t.lr_d = 2e-4;
    t.iters = 6000;
    t.lambda_speed = 3;
    m.mean_reversion = 0.01;
    t.keep_every = 1000;
  } else {
    throw UsageError("--preset must be 'cpu' or 'paper', got '" + preset + "'");
  }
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

std::string csv_row(const models::StepStats& s, double seconds) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%lld,%d,%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.3f\n",
                static_cast<long long>(s.iteration), s.observed, s.burn_in, s.d_loss, s.d_frame, s.d_marginal, s.d_joint, s.g_loss,
                s.g_adversarial, s.g_l2, s.g_reconstruction, s.g_speed, s.g_grad_norm, s.d_grad_norm, seconds);
  return buf;
}

/// On resume the CSV keeps exactly the rows up to the checkpoint's iteration, so a resumed log
/// equals an uninterrupted one. A run killed (SIGKILL, power loss) after its last checkpoint can
/// leave further rows and a half-written last line; a line without its '\n' is dropped, since
/// its leading digits are not the iteration it was ("1" of "13,...").
void truncate_csv(const std::string& path, std::int64_t iteration) {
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
  if (header) kept << kCsvHeader;
  data::write_file_atomic(path, kept.str());
}

/// The log must be on disk before a checkpoint that claims its rows: a failed write (disk full)
/// stops the run with the previous checkpoint, which matches what the log holds.
void flush_csv(std::ofstream& csv, const std::string& run, std::int64_t last_saved) {
  csv.flush();
  if (!csv)
    throw std::runtime_error("cannot append to " + losses_path(run) + " (disk full?); stopped, the last checkpoint (iteration " +
                             std::to_string(last_saved) + ") is kept in " + checkpoint_path(run));
}

void save(const std::string& run, const models::Trainer& trainer) {
  nn::save_checkpoint(checkpoint_path(run), trainer.checkpoint());
}

int run_train(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Train SUHMo. Without --data, trains on the built-in synthetic dataset.");
  // clang-format off
  opts.add_options()
    ("data", "dataset folder (.npy tracks + optional manifest.csv); default: built-in synthetic data", cxxopts::value<std::string>())
    ("split", "manifest split to train on", cxxopts::value<std::string>()->default_value("train"))
    ("out", "run directory (checkpoint.bin, losses.csv)", cxxopts::value<std::string>())
    ("resume", "continue the run in --out from its checkpoint")
    ("preset", "cpu (default: 2-core sized) or paper (hidden 1024, batch 120, lr 2e-5/1e-5, decay x0.1 at 60k)", cxxopts::value<std::string>()->default_value("cpu"))
    ("variant", "rnn or transformer", cxxopts::value<std::string>()->default_value("rnn"))
    ("d-variant", "sequence discriminators: rnn or transformer (default: the same as --variant)", cxxopts::value<std::string>())
    ("hidden", "LSTM hidden / MLP width", cxxopts::value<int>())
    ("embed", "Transformer G embedding width", cxxopts::value<int>())
    ("embed-d", "Transformer D embedding width", cxxopts::value<int>())
    ("anchor", "G also sees x_t - x_0, its displacement from the reference, at every step (not in the paper; on in the cpu preset)")
    ("no-anchor", "turn the anchor input off (the paper's generator)")
    ("no-head-skip", "Transformer G: the head sees the attention output only (before 2026-12-15)")
    ("mean-reversion", "x_t = x_{t-1} + v_t - K (x_{t-1} - x_0): pull towards the reference (0 = off, the paper)", cxxopts::value<double>())
    ("velocity-modes", "G's velocity is a combination of the K principal directions of real velocities (0 = free, the paper; cpu preset: 24)", cxxopts::value<int>())
    ("attention-window", "Transformer G attends to the last N steps (0 = all, the paper; default 64)", cxxopts::value<int>())
    ("batch", "sequences per step (even)", cxxopts::value<int>())
    ("iters", "total iterations", cxxopts::value<long long>())
    ("lr-g", "generator learning rate", cxxopts::value<double>())
    ("lr-d", "discriminator learning rate", cxxopts::value<double>())
    ("lr-step", "decay both learning rates every N iterations (0 = never)", cxxopts::value<long long>())
    ("lr-gamma", "learning-rate decay factor", cxxopts::value<double>())
    ("clip", "global gradient-norm clip (0 = off)", cxxopts::value<double>())
    ("lambda-l2", "weight of the L2 term to the real continuation", cxxopts::value<double>())
    ("lambda-rec", "weight of the reconstruction L2 on observed frames (authors' code: 1e-3)", cxxopts::value<double>())
    ("speed-match", "weight of the velocity moment-matching term (not in the paper; 0 = off): the mean and second moment of G's velocities along the data's principal directions are pulled to the data's; cpu preset: 3", cxxopts::value<double>())
    ("ema", "keep an exponential moving average of G's weights with this decay, used by generate/eval (not in the paper; 0 = off)", cxxopts::value<double>())
    ("warmup", "first N iterations: G trained by the L2 term alone (D trains meanwhile)", cxxopts::value<long long>())
    ("burn-in", "anti-drift: in a share of the steps G first free-runs up to N frames without gradients (0 = off, the paper; cpu preset: 360)", cxxopts::value<int>())
    ("burn-in-share", "share of the steps with a burn-in (default 0.5)", cxxopts::value<double>())
    ("pred-len", "generated frames per training sequence", cxxopts::value<int>())
    ("max-observed", "up to this many real frames before generating", cxxopts::value<int>())
    ("windows", "discriminator windows: random (paper), grid (authors' code) or full (no multi-scale)", cxxopts::value<std::string>())
    ("windows-per-step", "random windows per D evaluation", cxxopts::value<int>())
    ("l2-only", "baseline: L2 loss only, no discriminators")
    ("delta", "baseline: offsets from the first frame instead of velocities (rnn)")
    ("one-sample-d", "ablation: the joint D is replaced by a second marginal D")
    ("one-sample-g", "ablation: no pair mixing in the generator")
    ("zero-init", "RNN G starts from a zero state instead of the learned initial state")
    ("no-spectral-norm-d", "no spectral normalisation in the discriminators' MLPs")
    ("spectral-norm-g", "spectral normalisation on the generator head too (authors' code)")
    ("same-track-pairs", "pairs are two windows of the same track (default: random pairs)")
    ("no-augment", "no rescale/translation/mirror augmentation")
    ("centre-frames", "VoxCeleb2-style per-frame centring (removes head translation)")
    ("seed", "random seed", cxxopts::value<unsigned long long>()->default_value("1"))
    ("threads", "OpenMP threads (0 = OMP_NUM_THREADS or all cores)", cxxopts::value<int>()->default_value("0"))
    ("checkpoint-every", "iterations between checkpoints", cxxopts::value<long long>()->default_value("200"))
    ("keep-every", "also keep a snapshot every N iterations in RUNDIR/snapshots/ITER (a run directory each, for generate/eval "
                   "and scripts/select_snapshot.py; 0 = none; cpu preset: 1000; on --resume it may change)",
     cxxopts::value<long long>())
    ("time-budget", "stop (with a checkpoint) after this many seconds of training", cxxopts::value<double>()->default_value("0"))
    ("quiet", "no progress lines")
    ("h,help", "show this help");
  // clang-format on
  auto a = parse_strict(opts, argc, argv);
  if (a.count("help")) {
    std::printf("%s\n", opts.help().c_str());
    return 0;
  }
  if (!a.count("out")) throw UsageError("--out RUNDIR is required");
  const std::string run = a["out"].as<std::string>();
  set_threads(a["threads"].as<int>());
  const bool resume = a.count("resume") > 0;

  ModelConfig m;
  TrainConfig t;
  if (resume) {
    if (!fs::exists(checkpoint_path(run))) throw std::runtime_error(checkpoint_path(run) + ": nothing to resume (no checkpoint)");
    nn::Checkpoint c = nn::load_checkpoint(checkpoint_path(run));
    if (c.kind != models::kCheckpointKind)
      throw nn::CheckpointError(checkpoint_path(run) + ": not a SUHMo checkpoint (kind '" + c.kind + "')");
    auto it = c.extra.find("train_config");
    if (it == c.extra.end()) throw nn::CheckpointError(checkpoint_path(run) + ": no training configuration");
    try {
      m = ModelConfig::parse(c.config);
      t = TrainConfig::parse(it->second);
    } catch (const std::invalid_argument& e) {
      throw nn::CheckpointError(checkpoint_path(run) + ": " + e.what());
    }
    // Every flag of the run's configuration; only --iters (and how the run is driven) may change.
    for (const char* flag : {"preset", "variant", "d-variant", "hidden", "embed", "embed-d", "attention-window", "anchor", "no-anchor",
                             "no-head-skip", "mean-reversion", "velocity-modes", "batch", "lr-g", "lr-d", "lr-step", "lr-gamma", "clip",
                             "lambda-l2", "lambda-rec", "speed-match", "ema", "warmup", "windows", "windows-per-step", "pred-len",
                             "max-observed", "burn-in", "burn-in-share", "l2-only", "delta", "one-sample-d", "one-sample-g", "zero-init",
                             "no-spectral-norm-d", "spectral-norm-g", "same-track-pairs", "no-augment", "centre-frames", "seed"})
      if (a.count(flag)) throw UsageError(std::string("--") + flag + " cannot change on --resume (the run's configuration is in its checkpoint)");
    if (a.count("iters")) t.iters = a["iters"].as<long long>();
  } else {
    if (fs::exists(checkpoint_path(run)))
      throw UsageError(run + " already holds a run (checkpoint.bin); use --resume to continue it or another --out");
    apply_preset(a["preset"].as<std::string>(), m, t);
    try {
      m.variant = models::parse_variant(a["variant"].as<std::string>());
      if (a.count("d-variant")) m.d_variant = models::parse_variant(a["d-variant"].as<std::string>());
      // cpu preset: LSTM sequence discriminators for both variants (measured, docs/training.md:
      // with Transformer discriminators the Transformer G settles on slow motion).
      else if (a["preset"].as<std::string>() == "cpu") m.d_variant = models::Variant::Rnn;
      if (a.count("windows")) m.windows = models::parse_window_mode(a["windows"].as<std::string>());
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
    if (a.count("hidden")) m.hidden = a["hidden"].as<int>();
    if (a.count("embed")) m.embed = a["embed"].as<int>();
    if (a.count("embed-d")) m.embed_d = a["embed-d"].as<int>();
    if (a.count("attention-window")) m.attention_window = a["attention-window"].as<int>();
    if (a.count("pred-len")) m.pred_len = a["pred-len"].as<int>();
    if (a.count("max-observed")) m.max_observed = a["max-observed"].as<int>();
    if (a.count("windows-per-step")) m.windows_per_step = a["windows-per-step"].as<int>();
    m.adversarial = !a.count("l2-only");
    m.delta = a.count("delta") > 0;
    m.joint_d = !a.count("one-sample-d");
    m.pair_g = !a.count("one-sample-g");
    if (a.count("anchor") && a.count("no-anchor")) throw UsageError("--anchor and --no-anchor contradict each other");
    if (a.count("anchor")) m.anchor_input = true;
    if (a.count("no-anchor")) m.anchor_input = false;
    if (a.count("no-head-skip")) m.head_skip = false;
    if (a.count("mean-reversion")) m.mean_reversion = a["mean-reversion"].as<double>();
    if (a.count("velocity-modes")) m.velocity_modes = a["velocity-modes"].as<int>();
    // The delta baseline predicts offsets, not velocities: the preset's velocity modes do not
    // apply to it (asking for them explicitly is refused by ModelConfig::validate).
    if (m.delta && !a.count("velocity-modes")) m.velocity_modes = 0;
    if (m.delta && !a.count("mean-reversion")) m.mean_reversion = 0;  // likewise
    m.learned_init = !a.count("zero-init");
    m.spectral_norm_d = !a.count("no-spectral-norm-d");
    m.spectral_norm_g = a.count("spectral-norm-g") > 0;
    if (a.count("batch")) t.batch = a["batch"].as<int>();
    if (a.count("iters")) t.iters = a["iters"].as<long long>();
    if (a.count("lr-g")) t.lr_g = a["lr-g"].as<double>();
    if (a.count("lr-d")) t.lr_d = a["lr-d"].as<double>();
    if (a.count("lr-step")) t.lr_step = a["lr-step"].as<long long>();
    if (a.count("lr-gamma")) t.lr_gamma = a["lr-gamma"].as<double>();
    if (a.count("clip")) t.clip = a["clip"].as<double>();
    if (a.count("lambda-l2")) t.lambda_l2 = a["lambda-l2"].as<double>();
    if (a.count("lambda-rec")) t.lambda_rec = a["lambda-rec"].as<double>();
    if (a.count("ema")) t.ema_decay = a["ema"].as<double>();
    if (a.count("speed-match")) t.lambda_speed = a["speed-match"].as<double>();
    // The L2-only baseline is trained by the L2 term alone: the preset's moment matching would
    // make it another model (asked for explicitly, it is kept).
    if (!m.adversarial && !a.count("speed-match")) t.lambda_speed = 0;
    if (a.count("warmup")) t.warmup_iters = a["warmup"].as<long long>();
    if (a.count("burn-in")) t.burn_in = a["burn-in"].as<int>();
    if (a.count("burn-in-share")) t.burn_in_share = a["burn-in-share"].as<double>();
    t.same_track_pairs = a.count("same-track-pairs") > 0;
    t.augment = !a.count("no-augment");
    t.centre_frames = a.count("centre-frames") > 0;
    t.seed = a["seed"].as<unsigned long long>();
  }
  try {
    m.validate();
    t.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const long long every = a["checkpoint-every"].as<long long>();
  require_range<long long>("checkpoint-every", every, 1, 1000000000);
  if (a.count("keep-every")) {
    t.keep_every = a["keep-every"].as<long long>();
    require_range<long long>("keep-every", static_cast<long long>(t.keep_every), 0, 1000000000);
  }
  const long long keep_every = t.keep_every;
  const double budget = a["time-budget"].as<double>();
  if (budget < 0) throw UsageError("--time-budget must be >= 0");

  fs::create_directories(run);
  std::string data_dir, split = a["split"].as<std::string>();
  if (a.count("data")) {
    data_dir = a["data"].as<std::string>();
  } else {
    data_dir = synth_data_path(run);
    if (!fs::exists(data_dir + "/manifest.csv")) {
      data::SynthSummary s = data::write_synthetic_dataset(data_dir, data::SynthOptions{});
      std::printf("built-in synthetic data: %d clips of %d frames in %s\n", s.clips, s.frames, data_dir.c_str());
    }
  }
  std::vector<Track> tracks = data::load_dataset(data_dir, split);
  models::Trainer trainer(m, t, std::move(tracks));
  if (resume) {
    trainer.restore(nn::load_checkpoint(checkpoint_path(run)));
    truncate_csv(losses_path(run), trainer.iteration());
    std::printf("resuming %s at iteration %lld of %lld\n", run.c_str(), static_cast<long long>(trainer.iteration()),
                static_cast<long long>(t.iters));
  } else {
    data::write_file_atomic(losses_path(run), kCsvHeader);
    save(run, trainer);  // iteration 0: a run directory always holds a loadable checkpoint
  }
  std::printf("training %s SUHMo (%s%s%s%s), hidden %d, batch %d, %lld iterations, data %s [%s]\n",
              models::to_string(m.variant), m.adversarial ? "GAN" : "L2-only", m.delta ? ", delta-based" : "",
              m.joint_d ? "" : ", one-sample D", m.pair_g ? "" : ", one-sample G", m.hidden, t.batch,
              static_cast<long long>(t.iters), data_dir.c_str(), split.c_str());

  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  std::ofstream csv(losses_path(run), std::ios::app);
  if (!csv) throw std::runtime_error("cannot open " + losses_path(run) + " for appending");
  const bool tty = isatty(fileno(stdout));
  const bool quiet = a.count("quiet") > 0;
  const auto start = std::chrono::steady_clock::now();
  const std::int64_t first = trainer.iteration();
  std::int64_t last_saved = first;  // iteration of the checkpoint on disk
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  while (trainer.iteration() < t.iters) {
    models::StepStats s = trainer.step();
    if (!s.finite()) {
      std::fprintf(stderr, "%s: error: non-finite loss at iteration %lld (D %g, G %g); stopped, the last good checkpoint "
                   "(iteration %lld) is kept in %s\n", argv[0], static_cast<long long>(s.iteration), s.d_loss, s.g_loss,
                   static_cast<long long>(last_saved), checkpoint_path(run).c_str());
      return 1;
    }
    csv << csv_row(s, elapsed());
    const std::int64_t done = trainer.iteration() - first;
    const bool last = trainer.iteration() == t.iters;
    if (trainer.iteration() % every == 0 || last) {
      flush_csv(csv, run, last_saved);
      save(run, trainer);
      last_saved = trainer.iteration();
    }
    if (keep_every > 0 && trainer.iteration() % keep_every == 0) {
      // GAN quality moves up and down during training: snapshots let a model be selected on
      // held-out data afterwards (scripts/select_snapshot.py), not just the last one taken.
      char name[32];
      std::snprintf(name, sizeof name, "%08lld", static_cast<long long>(trainer.iteration()));
      const std::string dir = run + "/snapshots/" + name;
      std::error_code ec;
      fs::create_directories(dir, ec);
      if (ec) throw std::runtime_error("cannot create " + dir + ": " + ec.message());
      nn::save_checkpoint(checkpoint_path(dir), trainer.checkpoint());
    }
    if (!quiet && (tty ? done % 10 == 0 : done % 100 == 0 || last)) {
      double rate = static_cast<double>(done) / std::max(elapsed(), 1e-9);
      std::printf("%s iter %lld/%lld  %.2f it/s  ETA %s  D %.3f (frame %.3f marg %.3f joint %.3f)  G %.4f (adv %.3f l2 %.5f)%s",
                  tty ? "\r" : "", static_cast<long long>(trainer.iteration()), static_cast<long long>(t.iters), rate,
                  format_duration(static_cast<double>(t.iters - trainer.iteration()) / std::max(rate, 1e-9)).c_str(),
                  s.d_loss, s.d_frame, s.d_marginal, s.d_joint, s.g_loss, s.g_adversarial, s.g_l2, tty ? "" : "\n");
      std::fflush(stdout);
    }
    if (g_stop_signal != 0 || (budget > 0 && elapsed() >= budget)) {
      flush_csv(csv, run, last_saved);
      save(run, trainer);
      bool signalled = g_stop_signal != 0;
      std::printf("\n%s at iteration %lld; checkpoint saved in %s (continue with --resume)\n",
                  signalled ? "interrupted" : "time budget reached", static_cast<long long>(trainer.iteration()), run.c_str());
      return signalled ? 128 + g_stop_signal : 0;
    }
  }
  std::printf("%sdone: %lld iterations in %s; model in %s\n", tty && !quiet ? "\n" : "", static_cast<long long>(trainer.iteration()),
              format_duration(elapsed()).c_str(), run.c_str());
  return 0;
}

}  // namespace

SUHMO_COMMAND("train", "train SUHMo (or a baseline/ablation) into a run directory", run_train);

}  // namespace suhmo::cli
