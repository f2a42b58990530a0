// Fault tests of `suhmo train`: SIGKILL at random moments, SIGINT/SIGTERM/SIGHUP, resumed runs
// that reproduce an uninterrupted one, and a full disk (simulated with a file-size limit).
// Every run is a tiny model (--hidden 16 --batch 4 --pred-len 8) on 4 synthetic clips.
#include <catch2/catch.hpp>

#include <fstream>
#include <random>

#include "models/config.hpp"
#include "models/trainer.hpp"
#include "data/npy.hpp"
#include "nn/checkpoint.hpp"
#include "test_reliability_util.hpp"

using namespace suhmo;
using namespace reliability;

namespace {

constexpr long long kIters = 24;

/// Iteration stored in a run's checkpoint (the checkpoint must load).
long long checkpoint_iteration(const fs::path& run) {
  const nn::Checkpoint c = nn::load_checkpoint((run / "checkpoint.bin").string());
  return std::stoll(c.extra.at("iteration"));
}

/// losses.csv of an uninterrupted run of kIters iterations (made once).
const std::vector<std::string>& reference_rows() {
  static const std::vector<std::string> rows = [] {
    const fs::path run = temp_dir("reference") / "run";
    const Result r = exec_ok(train_args(run, kIters, 5));
    (void)r;
    std::vector<std::string> v = loss_rows(run);
    REQUIRE(v.size() == kIters + 1);
    return v;
  }();
  return rows;
}

/// Waits until the run has written `rows` loss rows (so training, and the signal handlers, run).
void wait_for_rows(Child& c, const fs::path& run, std::size_t rows) {
  while (c.running() && csv_rows(run) < rows) {
    REQUIRE(c.seconds() < 60);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

}  // namespace

TEST_CASE("SIGKILL at random moments always leaves a loadable checkpoint, and --resume finishes the run "
          "with the losses of an uninterrupted one", "[reliability]") {
  const std::vector<std::string>& expected = reference_rows();
  const fs::path run = temp_dir("sigkill") / "run";
  std::random_device rd;
  const unsigned seed = rd();
  INFO("kill-time seed " << seed);
  std::mt19937 rng(seed);

  int kills = 0;
  long long last = -1;
  for (int attempt = 0; attempt < 12 && kills < 5; ++attempt) {
    const bool resume = fs::exists(run / "checkpoint.bin");
    Child c(resume ? resume_args(run, kIters) : train_args(run, kIters));
    // Once a step has been logged, kill within the next ~3 steps: usually mid-step, often in the
    // middle of writing checkpoint.bin.tmp (--checkpoint-every 1 saves after every step).
    wait_for_rows(c, run, static_cast<std::size_t>(std::max<long long>(last, 0) + 1));
    std::this_thread::sleep_for(std::chrono::microseconds(std::uniform_int_distribution<int>(0, 60000)(rng)));
    if (!c.running()) break;  // finished before the kill
    c.send(SIGKILL);
    const Result r = c.wait();
    REQUIRE(r.signal == SIGKILL);
    ++kills;
    REQUIRE(fs::exists(run / "checkpoint.bin"));
    const long long it = checkpoint_iteration(run);  // throws (fails the test) if corrupt
    CHECK(it >= last);
    CHECK(it <= kIters);
    last = it;
  }
  CHECK(kills >= 3);
  const Result r = exec_suhmo(resume_args(run, kIters));
  REQUIRE(r.code == 0);
  CHECK(checkpoint_iteration(run) == kIters);
  CHECK(loss_rows(run) == expected);
}

TEST_CASE("SIGINT, SIGTERM and SIGHUP save a checkpoint and exit 128+signal; the run resumes to the same losses",
          "[reliability]") {
  const std::vector<std::string>& expected = reference_rows();
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {  // SIGHUP: the terminal or ssh session closed
    DYNAMIC_SECTION("signal " << sig) {
      const fs::path run = temp_dir("stop_" + std::to_string(sig)) / "run";
      {
        // Checkpoints every 7 iterations: the stop must save where it is, not at the last multiple.
        Child c(train_args(run, kIters, 7));
        wait_for_rows(c, run, 1);
        c.send(sig);
        const Result r = c.wait();
        REQUIRE(r.code == 128 + sig);
        CHECK(r.out.find("checkpoint saved") != std::string::npos);
      }
      const long long it = checkpoint_iteration(run);
      CHECK(it >= 1);
      CHECK(it < kIters);
      CHECK(csv_rows(run) == static_cast<std::size_t>(it));  // the log matches the checkpoint
      const Result r = exec_suhmo(resume_args(run, kIters, 7));
      REQUIRE(r.code == 0);
      CHECK(r.out.find("resuming") != std::string::npos);
      CHECK(loss_rows(run) == expected);
    }
  }
}

TEST_CASE("a resumed run's log drops rows written after the checkpoint, even a half-written last line",
          "[reliability]") {
  const std::vector<std::string>& expected = reference_rows();
  const fs::path run = temp_dir("partial_csv") / "run";
  REQUIRE(exec_ok(train_args(run, 10, 5)).code == 0);
  // Pretend a kill hit after iteration 10's checkpoint with rows 11, 12 and part of 13 flushed
  // ("1" is what a partial "13,..." line can look like; it must not pass for iteration 1).
  std::string csv = slurp(run / "losses.csv");
  csv += expected[11] + ",0.1\n" + expected[12] + ",0.2\n1";
  spit(run / "losses.csv", csv);
  const Result r = exec_suhmo(resume_args(run, kIters, 5));
  REQUIRE(r.code == 0);
  CHECK(loss_rows(run) == expected);
}

TEST_CASE("a full disk (file-size limit) gives a clear error and keeps the last good checkpoint", "[reliability]") {
  const fs::path run = temp_dir("full_disk") / "run";
  REQUIRE(exec_ok(train_args(run, 3, 3)).code == 0);
  const std::string good = slurp(run / "checkpoint.bin");
  REQUIRE(good.size() > 4000);

  SECTION("resume: the first save fails") {
    Options o;
    o.fsize_limit = static_cast<long long>(good.size() / 2);  // the CSV fits, a checkpoint does not
    const Result r = exec_suhmo(resume_args(run, 8, 2), o);
    CHECK(r.code == 1);
    CHECK(r.err.find("checkpoint.bin") != std::string::npos);
    CHECK(r.err.find("File too large") != std::string::npos);
    CHECK(r.err.find("unchanged") != std::string::npos);
    CHECK(slurp(run / "checkpoint.bin") == good);
    CHECK(!fs::exists(run / "checkpoint.bin.tmp"));
    CHECK(checkpoint_iteration(run) == 3);
    // Space is back: the run continues from the kept checkpoint.
    const Result again = exec_suhmo(resume_args(run, 8, 2));
    REQUIRE(again.code == 0);
    CHECK(checkpoint_iteration(run) == 8);
    CHECK(csv_rows(run) == 8);
  }
  SECTION("a new run on a full disk leaves no partial checkpoint") {
    const fs::path fresh = temp_dir("full_disk_new") / "run";
    Options o;
    o.fsize_limit = 1000;
    const Result r = exec_suhmo(train_args(fresh, 4), o);
    CHECK(r.code == 1);
    CHECK(r.err.find("File too large") != std::string::npos);
    CHECK(!fs::exists(fresh / "checkpoint.bin"));
    CHECK(!fs::exists(fresh / "checkpoint.bin.tmp"));
  }
  SECTION("the loss log failing to grow is an error too, before the checkpoint moves past it") {
    Options o;
    o.fsize_limit = static_cast<long long>(slurp(run / "losses.csv").size() + 400);  // ~3 more rows
    const Result r = exec_suhmo(resume_args(run, 20, 10), o);
    CHECK(r.code == 1);
    CHECK(r.err.find("losses.csv") != std::string::npos);
    CHECK(checkpoint_iteration(run) == 3);
  }
}

TEST_CASE("--keep-every leaves loadable snapshots that generate, and is range-checked", "[reliability]") {
  const fs::path run = temp_dir("snapshots") / "run";
  std::vector<std::string> args = train_args(run, 6, 3);
  args.insert(args.end(), {"--keep-every", "2"});
  exec_ok(args);
  for (long long it : {2, 4, 6}) {
    char name[32];
    std::snprintf(name, sizeof name, "%08lld", it);
    const fs::path snap = run / "snapshots" / name;
    INFO(snap);
    REQUIRE(checkpoint_iteration(snap) == it);
  }
  REQUIRE_FALSE(fs::exists(run / "snapshots" / "00000003"));
  const fs::path out = run.parent_path() / "g.npy";
  fs::path reference;
  for (const auto& e : fs::directory_iterator(fs::path(tiny_data()) / "train"))
    if (e.path().extension() == ".npy") reference = e.path();
  REQUIRE_FALSE(reference.empty());
  exec_ok({"generate", "--model", (run / "snapshots" / "00000004").string(), "--reference", reference.string(), "--frames", "5",
           "--samples", "2", "--out", out.string()});
  REQUIRE(fs::exists(out));
  // generate --gif: model to GIF in one command; a bad name is refused before anything is written.
  const fs::path gif = run.parent_path() / "g.gif";
  const std::vector<std::string> with_gif = {"generate", "--model", (run / "snapshots" / "00000004").string(), "--reference",
                                             reference.string(), "--frames", "5", "--samples", "2", "--out",
                                             (run.parent_path() / "g2.npy").string(), "--gif"};
  std::vector<std::string> bad_gif = with_gif;
  bad_gif.push_back((run.parent_path() / "g.png").string());
  const Result refused = exec_suhmo(bad_gif);
  CHECK(refused.code != 0);
  CHECK(refused.err.find("--gif") != std::string::npos);
  CHECK_FALSE(fs::exists(run.parent_path() / "g2.npy"));
#ifdef SUHMO_HAVE_GIFLIB
  std::vector<std::string> good_gif = with_gif;
  good_gif.push_back(gif.string());
  exec_ok(good_gif);
  std::ifstream in(gif, std::ios::binary);
  std::string magic(6, '\0');
  in.read(magic.data(), 6);
  CHECK(magic == "GIF89a");
#endif
  std::vector<std::string> bad = train_args(run.parent_path() / "bad", 2);
  bad.insert(bad.end(), {"--keep-every", "-1"});
  const Result r = exec_suhmo(bad);
  CHECK(r.code != 0);
  CHECK(r.err.find("--keep-every") != std::string::npos);
}

TEST_CASE("the cpu preset's training configuration, what the baselines drop from it, and --keep-every on resume",
          "[reliability]") {
  const fs::path dir = temp_dir("preset");
  auto configuration = [&](const std::string& name, std::vector<std::string> extra) {
    const fs::path run = dir / name;
    std::vector<std::string> args{"train", "--data", tiny_data(), "--out", run.string(), "--hidden", "8", "--batch", "4",
                                  "--pred-len", "6", "--iters", "1", "--threads", "1", "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    exec_ok(args);
    const nn::Checkpoint c = nn::load_checkpoint((run / "checkpoint.bin").string());
    return std::make_pair(models::ModelConfig::parse(c.config), models::TrainConfig::parse(c.extra.at("train_config")));
  };
  const auto [gan, gan_training] = configuration("gan", {});
  CHECK(gan_training.lambda_speed == 3.0);
  CHECK(gan_training.lambda_offset == 10.0);
  CHECK(gan.expected_shape_reversion);  // the preset's values for the RNN
  CHECK(gan.reversion_room);
  CHECK(gan.return_room);
  CHECK(gan.mean_reversion == 0.05);
  CHECK(gan.output_space == models::OutputSpace::PoseExpression);
  CHECK(gan.expression_bound == 1.0);
  CHECK(gan.expression_modes == 8);
  CHECK(gan.scaled_steps);
  CHECK(gan.bounded_state);
  CHECK(gan.velocity_modes == 0);  // the pose + expression step replaces the velocity
  CHECK(gan_training.keep_every == 500);
  CHECK(gan.noise_dim == 16);
  CHECK(gan_training.lambda_spread == 3.0);
  const auto [landmarks, landmarks_training] = configuration("landmarks", {"--output-space", "landmarks"});
  CHECK(landmarks.velocity_modes == 24);
  CHECK_FALSE(landmarks.scaled_steps);
  CHECK_FALSE(landmarks.bounded_state);
  CHECK_FALSE(landmarks.return_room);  // the landmark output has no expression coefficients
  CHECK(landmarks.expression_bound == models::ModelConfig{}.expression_bound);
  CHECK(gan_training.ema_decay == 0.0);
  CHECK(gan.discriminator_variant() == models::Variant::Rnn);
  const auto [transformer, transformer_training] = configuration("transformer", {"--variant", "transformer"});
  CHECK(transformer.discriminator_variant() == models::Variant::Rnn);  // LSTM discriminators in the cpu preset
  CHECK(transformer_training.lambda_spread == 1.0);  // the preset's values for the Transformer
  CHECK(transformer_training.ema_decay == 0.99);
  CHECK(transformer.expected_shape_reversion);  // the rooms, as for the RNN
  CHECK(transformer.reversion_room);
  CHECK(transformer.return_room);
  const auto [transformer_asked, transformer_asked_training] =
      configuration("transformer_spread", {"--variant", "transformer", "--lambda-spread", "3"});
  CHECK(transformer_asked_training.lambda_spread == 3.0);  // a flag beats the preset's variant value
  const auto [paper_d, paper_d_training] = configuration("transformer_d", {"--variant", "transformer", "--d-variant", "transformer"});
  CHECK(paper_d.discriminator_variant() == models::Variant::Transformer);
  const auto [l2, l2_training] = configuration("l2only", {"--adversarial=false"});
  CHECK(l2_training.lambda_speed == 0.0);  // L2-only means the L2 term alone
  CHECK(l2_training.lambda_offset == 0.0);
  CHECK(l2_training.lambda_spread == 0.0);
  CHECK(l2.noise_dim == 0);
  CHECK(l2.return_room);  // the generator's structure stays: L2-only is the same generator without D
  // Turning off what the RNN's rooms rest on turns them off too.
  const auto [no_expected, no_expected_training] = configuration("no_expected_shape", {"--expected-shape-reversion=false"});
  CHECK_FALSE(no_expected.reversion_room);
  CHECK_FALSE(no_expected.return_room);
  const auto [unbounded, unbounded_training] = configuration("unbounded_state", {"--bounded-state=false"});
  CHECK_FALSE(unbounded.return_room);
  CHECK(unbounded.expected_shape_reversion);
  const auto [no_room, no_room_training] = configuration("no_reversion_room", {"--reversion-room=false"});
  CHECK(no_room.expected_shape_reversion);
  CHECK_FALSE(no_room.return_room);
  const auto [l2_asked, l2_asked_training] = configuration("l2only_speed", {"--adversarial=false", "--lambda-speed", "2"});
  CHECK(l2_asked_training.lambda_speed == 2.0);
  const auto [delta, delta_training] = configuration("delta", {"--delta"});
  CHECK(delta.mean_reversion == 0.0);
  CHECK(delta.velocity_modes == 0);
  CHECK(delta.output_space == models::OutputSpace::Landmarks);
  CHECK_FALSE(delta.scaled_steps);
  CHECK_FALSE(delta.bounded_state);
  CHECK_FALSE(delta.expected_shape_reversion);
  CHECK_FALSE(delta.return_room);
  CHECK(delta_training.lambda_speed == 3.0);  // a loss, not a generator structure: the delta baseline keeps it
  const auto [actor, actor_training] = configuration("actor", {"--variant", "actor", "--embed", "8", "--latent", "4", "--vae-layers", "1"});
  CHECK(actor.output_space == models::OutputSpace::Landmarks);
  CHECK(actor.mean_reversion == 0.0);
  CHECK_FALSE(actor.anchor_input);
  CHECK(actor_training.lambda_speed == 0.0);
  CHECK(actor_training.lambda_offset == 0.0);
  CHECK(actor_training.burn_in == 0);
  CHECK(actor_training.lambda_spread == 0.0);
  CHECK(actor.noise_dim == 0);

  // keep_every is part of the run's configuration: a resumed run goes on keeping snapshots.
  const fs::path run = dir / "resumed";
  std::vector<std::string> args = train_args(run, 2, 1);
  args.insert(args.end(), {"--keep-every", "2"});
  exec_ok(args);
  exec_ok(resume_args(run, 4));
  CHECK(checkpoint_iteration(run / "snapshots" / "00000002") == 2);
  CHECK(checkpoint_iteration(run / "snapshots" / "00000004") == 4);
}

TEST_CASE("suhmo train --variant actor / hitdvae: a resumed run logs the same losses, and generate gives [S, N+1, 68, 2]",
          "[reliability][variational]") {
  for (const char* variant : {"actor", "hitdvae"}) {
    const fs::path dir = temp_dir(std::string("vae_") + variant);
    auto args = [&](const fs::path& run, long long iters) {
      std::vector<std::string> a = train_args(run, iters, 3);
      a.insert(a.end(), {"--variant", variant, "--embed", "8", "--latent", "4", "--vae-layers", "1"});
      return a;
    };
    const fs::path straight = dir / "straight", resumed = dir / "resumed";
    exec_ok(args(straight, 6));
    exec_ok(args(resumed, 3));
    exec_ok(resume_args(resumed, 6, 3));
    INFO(variant);
    const std::vector<std::string> rows = loss_rows(straight);
    REQUIRE(rows.size() == 7);
    CHECK(rows[0] == "iteration,loss,reconstruction,kl,grad_norm");
    CHECK(loss_rows(resumed) == rows);
    fs::path ref;  // frame 0 of a training track
    for (const auto& e : fs::directory_iterator(fs::path(tiny_data()) / "train"))
      if (e.path().extension() == ".npy") ref = e.path();
    REQUIRE(!ref.empty());
    const fs::path out = dir / "gen.npy";
    exec_ok({"generate", "--model", straight.string(), "--reference", ref.string(), "--frames", "20", "--samples", "2", "--out",
             out.string(), "--threads", "1"});
    const data::NpyArray a = data::read_npy(out.string());
    CHECK(a.shape == std::vector<std::size_t>{2, 21, 68, 2});
    // Snapshots are scored on the validation split as SUHMo's are; there is no D to log.
    const fs::path kept = dir / "kept";
    std::vector<std::string> keep = args(kept, 2);
    keep.insert(keep.end(), {"--keep-every", "2"});
    exec_ok(keep);
    CHECK(fs::exists(kept / "validation.csv"));
    CHECK(fs::exists(kept / "best" / "checkpoint.bin"));
    CHECK_FALSE(fs::exists(kept / "discriminator.csv"));
  }
}
