// The configuration tables (models/config_table.hpp): strict text parsing, the version
// migration on a run directory written before the tables existed (tests/golden/v1_run), and the
// flags derived from the tables.
#include <catch2/catch.hpp>

#include "models/animator.hpp"
#include "models/config.hpp"
#include "models/trainer.hpp"
#include "nn/checkpoint.hpp"
#include "test_reliability_util.hpp"

using namespace suhmo;
using namespace reliability;
using models::ModelConfig;
using models::TrainConfig;

namespace {

/// The text with `key`'s line replaced by `key=value` (or removed when value is empty).
std::string with(std::string text, const std::string& key, const std::string& value) {
  // At a line's start: "augment=" must not find "d_augment=".
  const std::size_t line = text.rfind(key + "=", 0) == 0 ? 0 : text.find("\n" + key + "=");
  REQUIRE(line != std::string::npos);
  const std::size_t at = line == 0 && text.rfind(key + "=", 0) == 0 ? 0 : line + 1;
  const std::size_t end = text.find('\n', at);
  text.replace(at, end + 1 - at, value.empty() ? "" : key + "=" + value + "\n");
  return text;
}

/// A run directory written by the code before the configuration tables (config_version 1): a
/// cpu-preset run of the smallest sizes (hidden 2, 2 velocity modes) at iteration 3, and its losses.csv continued to iteration 6 by that code.
const fs::path kV1Run = fs::path(SUHMO_SOURCE_DIR) / "tests/golden/v1_run";

}  // namespace

TEST_CASE("config texts: both parsers are strict about keys and values", "[config]") {
  const std::string model = ModelConfig{}.to_text(), train = TrainConfig{}.to_text();
  CHECK(model.rfind("config_version=" + std::to_string(models::kConfigVersion) + "\n", 0) == 0);
  CHECK(ModelConfig::parse(model).to_text() == model);
  CHECK(TrainConfig::parse(train).to_text() == train);
  CHECK_THROWS_WITH(ModelConfig::parse(model + "colour=blue\n"), Catch::Contains("unknown key 'colour'"));
  CHECK_THROWS_WITH(TrainConfig::parse(train + "colour=blue\n"), Catch::Contains("unknown key 'colour'"));
  CHECK_THROWS_WITH(TrainConfig::parse(train + "just a line\n"), Catch::Contains("not a key=value line"));
  CHECK_THROWS_WITH(TrainConfig::parse(train + "batch=32\n"), Catch::Contains("'batch' given twice"));
  CHECK_THROWS_WITH(TrainConfig::parse(with(train, "lr_g", "")), Catch::Contains("missing key 'lr_g'"));
  for (const char* bad : {"2", "yes", "", " 1", "1.0"}) {
    INFO(bad);
    CHECK_THROWS_WITH(TrainConfig::parse(with(train, "augment", bad)), Catch::Contains("augment"));
  }
  CHECK(!TrainConfig::parse(with(train, "augment", "false")).augment);
  CHECK(TrainConfig::parse(with(train, "same_track_pairs", "true")).same_track_pairs);
  for (const char* bad : {"32.0", "3e1", "+32", " 32", "32x", "0x20", "99999999999"}) {
    INFO(bad);
    CHECK_THROWS_WITH(TrainConfig::parse(with(train, "batch", bad)), Catch::Contains("batch"));
  }
  for (const char* bad : {"nan", "inf", "1e400", "0.5.", ""}) {
    INFO(bad);
    CHECK_THROWS_WITH(TrainConfig::parse(with(train, "lr_g", bad)), Catch::Contains("lr_g"));
  }
  CHECK(TrainConfig::parse(with(train, "seed", "18446744073709551615")).seed == 18446744073709551615ull);
  CHECK_THROWS_WITH(TrainConfig::parse(with(train, "seed", "18446744073709551616")), Catch::Contains("seed"));
  CHECK_THROWS_WITH(TrainConfig::parse(with(train, "seed", "-1")), Catch::Contains("seed"));
  CHECK_THROWS_WITH(ModelConfig::parse(with(model, "windows", "circle")), Catch::Contains("windows must be 'random', 'grid' or 'full'"));
  CHECK(ModelConfig::parse(with(model, "d_variant", "rnn")).d_variant == models::Variant::Rnn);
  CHECK(!ModelConfig::parse(with(model, "d_variant", "same")).d_variant);
}

TEST_CASE("config texts: validation names the setting, ranges and rules between settings", "[config]") {
  TrainConfig t;
  t.batch = 3;
  CHECK_THROWS_WITH(t.validate(), "batch must be even (B/2 pairs of sequences)");
  t.batch = 8192;
  CHECK_THROWS_WITH(t.validate(), "batch must be in [2, 4096], got 8192");
  t = TrainConfig{};
  t.lr_g = 1;
  CHECK_THROWS_WITH(t.validate(), "lr_g must be in (0, 1), got 1");
  ModelConfig m;
  m.min_window = 50;
  CHECK_THROWS_WITH(m.validate(), "min_window must be at most pred_len");
  m = ModelConfig{};
  m.delta = true;
  m.velocity_modes = 4;
  CHECK_THROWS_WITH(m.validate(), Catch::StartsWith("velocity_modes must be 0 with delta"));
  CHECK_THROWS_AS(ModelConfig::parse(with(ModelConfig{}.to_text(), "hidden", "1")), models::SettingError);
}

TEST_CASE("config texts: versions and the migration of version 1", "[config]") {
  const std::string model = ModelConfig{}.to_text(), train = TrainConfig{}.to_text();
  CHECK_THROWS_WITH(ModelConfig::parse(with(model, "config_version", std::to_string(models::kConfigVersion + 1))), Catch::Contains("newer suhmo"));
  CHECK_THROWS_WITH(ModelConfig::parse(with(model, "config_version", "two")), Catch::Contains("config_version"));
  // A version 1 text without the settings added during version 1 reads as the code of the time ran.
  std::string old_model = with(model, "config_version", "");
  for (const char* key : {"d_variant", "attention_window", "anchor_input", "head_skip", "mean_reversion", "velocity_modes"})
    old_model = with(old_model, key, "");
  const ModelConfig m = ModelConfig::parse(old_model);
  CHECK(!m.d_variant);
  CHECK(m.attention_window == 0);
  CHECK(!m.head_skip);
  std::string old_train = with(train, "config_version", "");
  for (const char* key : {"lambda_speed", "burn_in", "burn_in_share", "ema_decay", "keep_every"}) old_train = with(old_train, key, "");
  const TrainConfig t = TrainConfig::parse(old_train);
  CHECK(t.burn_in_share == 0.5);
  CHECK(t.keep_every == 0);
  // ...but a version 2 text must have every key.
  CHECK_THROWS_WITH(ModelConfig::parse(with(model, "head_skip", "")), Catch::Contains("missing key 'head_skip'"));
  // A version 6 text has no variational settings; it reads as the code of the time ran, and the
  // variational keys are required from version 7 on.
  ModelConfig non_default_vae;
  non_default_vae.latent = 5;
  non_default_vae.vae_layers = 3;
  non_default_vae.kl_weight = 0.5;
  non_default_vae.chain_windows = false;
  std::string v6_model = with(model, "config_version", "6");
  for (const char* key : {"latent", "vae_layers", "kl_weight", "chain_windows"}) v6_model = with(v6_model, key, "");
  CHECK(ModelConfig::parse(v6_model).to_text() == model);
  CHECK(ModelConfig::parse(non_default_vae.to_text()).to_text() != model);
  CHECK_THROWS_WITH(ModelConfig::parse(with(model, "kl_weight", "")), Catch::Contains("missing key 'kl_weight'"));
  // A version 14 run scored its snapshots with 4 sequences per validation reference, and its
  // resumed rows must compare with those.
  const std::string v14_train = with(with(train, "config_version", "14"), "validation_samples", "");
  CHECK(TrainConfig::parse(v14_train).validation_samples == 4);
  CHECK(TrainConfig{}.validation_samples == 16);
  CHECK_THROWS_WITH(TrainConfig::parse(with(train, "validation_samples", "")), Catch::Contains("missing key 'validation_samples'"));
  // A version 15 run judged its snapshots' pace against the validation references' own.
  const std::string v15_train = with(with(train, "config_version", "15"), "speed_against_train", "");
  CHECK_FALSE(TrainConfig::parse(v15_train).speed_against_train);
  CHECK(TrainConfig{}.speed_against_train);
  CHECK_THROWS_WITH(TrainConfig::parse(with(train, "speed_against_train", "")), Catch::Contains("missing key 'speed_against_train'"));
  // A version 16 run took one D step per G step.
  const std::string v16_train = with(with(train, "config_version", "16"), "d_steps", "");
  CHECK(TrainConfig::parse(v16_train).d_steps == 1);
  CHECK_THROWS_WITH(TrainConfig::parse(with(train, "d_steps", "")), Catch::Contains("missing key 'd_steps'"));
}

TEST_CASE("a run directory written before the configuration tables loads, and resumes as that code continued it",
          "[config][reliability]") {
  const nn::Checkpoint c = nn::load_checkpoint((kV1Run / "checkpoint.bin").string());
  REQUIRE(c.config.find("config_version") == std::string::npos);  // the fixture is a version 1 run
  const ModelConfig m = ModelConfig::parse(c.config);
  const TrainConfig t = TrainConfig::parse(c.extra.at("train_config"));
  CHECK(m.hidden == 2);
  CHECK(m.velocity_modes == 2);
  CHECK(t.lambda_speed == 3.0);
  CHECK(models::load_generator(kV1Run.string()).generator != nullptr);

  const fs::path run = temp_dir("v1_resume") / "run";
  fs::create_directories(run);
  fs::copy_file(kV1Run / "checkpoint.bin", run / "checkpoint.bin");
  fs::copy_file(kV1Run / "losses.csv", run / "losses.csv");
  exec_ok({"train", "--resume", "--data", tiny_data(), "--out", run.string(), "--iters", "6", "--threads", "1",
           "--checkpoint-every", "1", "--quiet"});
  const std::vector<std::string> resumed = loss_rows(run);
  const std::vector<std::string> expected = loss_rows(kV1Run / "continued");
  REQUIRE(expected.size() == 7);  // header + iterations 1..6
  CHECK(resumed == expected);
  // The resumed checkpoint is written in the current version and reads back as the same model.
  const nn::Checkpoint again = nn::load_checkpoint((run / "checkpoint.bin").string());
  CHECK(again.config.rfind("config_version=" + std::to_string(models::kConfigVersion) + "\n", 0) == 0);
  CHECK(ModelConfig::parse(again.config).to_text() == m.to_text());
}

TEST_CASE("train flags come from the tables: one per setting, booleans as --x / --x=false", "[config][reliability]") {
  const Result help = exec_ok({"train", "--help"});
  for (const auto& s : ModelConfig::settings()) CHECK(help.out.find("--" + s.flag()) != std::string::npos);
  for (const auto& s : TrainConfig::settings()) CHECK(help.out.find("--" + s.flag()) != std::string::npos);
  CHECK(help.out.find("cpu preset: 64") != std::string::npos);
  const std::string docs = slurp(fs::path(SUHMO_SOURCE_DIR) / "docs/training.md");  // its settings table
  for (const auto& s : ModelConfig::settings()) CHECK(docs.find("`--" + s.flag() + "`") != std::string::npos);
  for (const auto& s : TrainConfig::settings()) CHECK(docs.find("`--" + s.flag() + "`") != std::string::npos);

  const fs::path dir = temp_dir("config_flags");
  std::vector<std::string> args = train_args(dir / "run", 1);
  args.insert(args.end(), {"--augment=false", "--same-track-pairs", "--anchor-input=false", "--windows", "grid", "--min-window", "4"});
  exec_ok(args);
  const nn::Checkpoint c = nn::load_checkpoint((dir / "run" / "checkpoint.bin").string());
  const ModelConfig m = ModelConfig::parse(c.config);
  const TrainConfig t = TrainConfig::parse(c.extra.at("train_config"));
  CHECK(!t.augment);
  CHECK(t.same_track_pairs);
  CHECK(!m.anchor_input);
  CHECK(m.windows == models::WindowMode::Grid);
  CHECK(m.min_window == 4);

  // A bad value in a checkpoint's configuration is reported with the checkpoint's path.
  nn::Checkpoint bad = c;
  bad.extra["train_config"] = with(c.extra.at("train_config"), "batch", "5");
  nn::save_checkpoint((dir / "run" / "checkpoint.bin").string(), bad);
  const Result r = exec_suhmo(resume_args(dir / "run", 2));
  CHECK(r.code == 1);
  CHECK(r.err.find((dir / "run" / "checkpoint.bin").string()) != std::string::npos);
  CHECK(r.err.find("batch must be even") != std::string::npos);

  const Result bool_value = exec_suhmo([&] {
    std::vector<std::string> a = train_args(dir / "other", 1);
    a.push_back("--augment=maybe");
    return a;
  }());
  CHECK(bool_value.code == 2);
  CHECK(bool_value.err.find("--augment must be 0, 1, true or false") != std::string::npos);
}
