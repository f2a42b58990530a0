// Input validation through the CLI: every bad .npy, manifest, checkpoint and flag gives
// a message naming the file or flag and the problem, and a non-zero exit (1 for a bad file, 2
// for a bad flag), never a crash.
#include <catch2/catch.hpp>

#include <cstring>
#include <limits>

#include "data/manifest.hpp"
#include "data/npy.hpp"
#include "models/trainer.hpp"
#include "nn/checkpoint.hpp"
#include "test_reliability_util.hpp"

using namespace suhmo;
using namespace reliability;

namespace {

/// A header + payload .npy with an arbitrary header dict (encode_npy only writes good ones).
std::string npy_with_header(const std::string& dict, const std::string& payload) {
  std::string h = dict;
  while ((10 + h.size() + 1) % 64 != 0) h += ' ';
  h += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(h.size() & 0xff);
  out += static_cast<char>(h.size() >> 8);
  return out + h + payload;
}

std::string good_pose_npy() {
  std::vector<float> pose(136);
  for (int i = 0; i < 136; ++i) pose[i] = 100.0f + static_cast<float>((i * 37) % 50);
  return data::encode_npy({68, 2}, pose.data());
}

/// `suhmo ARGS`: exit code `code` and stderr holding every one of `needles`.
void expect_failure(const std::vector<std::string>& args, int code, const std::vector<std::string>& needles) {
  const Result r = exec_suhmo(args);
  INFO("stderr: " << r.err);
  CHECK(r.signal == 0);  // no crash
  CHECK(r.code == code);
  for (const std::string& n : needles) CHECK(r.err.find(n) != std::string::npos);
}

}  // namespace

TEST_CASE("bad .npy references: clear message naming the file, exit 1", "[reliability]") {
  const fs::path dir = temp_dir("npy");
  const std::string model = tiny_model().string();
  const std::string out = (dir / "out.npy").string();
  const std::string good = good_pose_npy();
  const std::string payload = good.substr(good.size() - 136 * 4);

  struct Case {
    const char* name;
    std::string bytes;
    const char* problem;
  };
  std::string nan_pose = good;
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  std::memcpy(nan_pose.data() + good.size() - 8, &nan, 4);
  std::string inf_pose = good;
  std::memcpy(inf_pose.data() + good.size() - 4, &inf, 4);
  const std::vector<Case> cases{
      {"empty", "", "bad magic"},
      {"magic", "PK\x03\x04 this is a zip file, not a .npy file at all", "bad magic"},
      {"version", std::string("\x93NUMPY\x07\x00", 8) + good.substr(8), "unsupported format version 7.0"},
      {"int32", npy_with_header("{'descr': '<i4', 'fortran_order': False, 'shape': (68, 2), }", payload),
       "unsupported dtype '<i4'"},
      {"uint8", npy_with_header("{'descr': '|u1', 'fortran_order': False, 'shape': (68, 2), }", payload.substr(0, 136)),
       "unsupported dtype '|u1'"},
      {"bigendian", npy_with_header("{'descr': '>f4', 'fortran_order': False, 'shape': (68, 2), }", payload),
       "big-endian"},
      {"fortran", npy_with_header("{'descr': '<f4', 'fortran_order': True, 'shape': (68, 2), }", payload),
       "fortran_order"},
      {"truncated", good.substr(0, good.size() - 10), "truncated data"},
      {"truncated_header", good.substr(0, 40), "truncated header"},
      {"trailing", good + "xx", "trailing garbage"},
      {"malformed", npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (68, 2) ", payload), "malformed header"},
      {"wrong_shape", npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (34, 4), }", payload),
       "expected a pose [68,2]"},
      {"nan", nan_pose, "NaN or Inf"},
      {"inf", inf_pose, "NaN or Inf"},
      {"huge_dim", npy_with_header("{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999999999999, 2), }", ""),
       "too large"},
      {"huge_count", npy_with_header("{'descr': '<f8', 'fortran_order': False, 'shape': (2000000000, 68, 2), }", ""),
       "more than 2^31 elements"},
      {"huge_but_short", npy_with_header("{'descr': '<f4', 'fortran_order': False, 'shape': (10000000, 68, 2), }", payload),
       "truncated data"},
  };
  for (const Case& c : cases) {
    DYNAMIC_SECTION(c.name) {
      const std::string path = (dir / (std::string(c.name) + ".npy")).string();
      spit(path, c.bytes);
      expect_failure({"generate", "--model", model, "--reference", path, "--out", out, "--frames", "4"}, 1,
                     {path, c.problem});
      CHECK(!fs::exists(out));
    }
  }
  SECTION("missing file") {
    expect_failure({"generate", "--model", model, "--reference", (dir / "nope.npy").string(), "--out", out}, 1,
                   {"nope.npy", "no such file"});
  }
  SECTION("the good file works") {
    const std::string path = (dir / "good.npy").string();
    spit(path, good);
    exec_ok({"generate", "--model", model, "--reference", path, "--out", out, "--frames", "4", "--samples", "2"});
    CHECK(data::read_npy(out).shape == std::vector<std::size_t>{2, 5, 68, 2});
  }
}

TEST_CASE("bad manifests: clear message naming the manifest and line, exit 1", "[reliability]") {
  const fs::path dir = temp_dir("manifest");
  // A dataset with two real tracks and a manifest we rewrite per case.
  const fs::path data = dir / "data";
  fs::create_directories(data);
  const data::Manifest source = data::read_manifest(tiny_data() + "/manifest.csv");
  REQUIRE(source.rows.size() >= 2);
  fs::copy_file(fs::path(tiny_data()) / source.rows[0].file, data / "a.npy");
  fs::copy_file(fs::path(tiny_data()) / source.rows[1].file, data / "b.npy");
  struct Case {
    const char* name;
    const char* csv;
    std::vector<std::string> needles;
  };
  const std::vector<Case> cases{
      {"no_file_column", "identity,split\nx,train\n", {"line 1", "lacks the required column 'file'"}},
      {"missing_file", "file,split\na.npy,train\nmissing.npy,train\n", {"line 3", "missing.npy", "does not exist"}},
      {"bad_fps", "file,fps,split\na.npy,twenty-five,train\n", {"line 2", "'fps'", "not a number"}},
      {"negative_fps", "file,fps,split\na.npy,-25,train\n", {"line 2", "must be positive"}},
      {"inf_width", "file,width,split\na.npy,inf,train\n", {"line 2", "'width'", "not a number"}},
      {"ragged", "file,split\na.npy,train,extra\n", {"line 2", "has 3 fields, the header has 2"}},
      {"duplicate", "file,split\na.npy,train\n./a.npy,train\n", {"line 3", "listed twice"}},
      {"quote", "file,split\n\"a.npy,train\n", {"unterminated quoted field"}},
      {"empty", "", {"empty manifest"}},
      {"fps_30", "file,fps,split\na.npy,25,train\nb.npy,30,train\n", {"line 3", "'b.npy' is at 30 fps", "25 fps only"}},
      {"long_field", nullptr, {"line 2", "... (5000001 bytes)"}},
      {"listed_folder", "file,split\na.npy,train\nsub,train\n", {"line 3", "is not a regular file"}},
  };
  for (const Case& c : cases) {
    DYNAMIC_SECTION(c.name) {
      spit(data / "manifest.csv", c.csv ? std::string(c.csv) : "file,fps,split\na.npy," + std::string(5000000, '9') + "x,train\n");
      fs::create_directories(data / "sub");
      std::vector<std::string> needles = c.needles;
      needles.push_back((data / "manifest.csv").string());
      std::vector<std::string> args = train_args(dir / ("run_" + std::string(c.name)), 2);
      args[2] = data.string();  // --data
      expect_failure(args, 1, needles);
    }
  }
  SECTION("a manifest saved with a UTF-8 byte-order mark reads as without it") {
    spit(data / "manifest.csv", "\xEF\xBB\xBF" "file,split\na.npy,train\nb.npy,train\n");
    std::vector<std::string> args = train_args(dir / "run_bom", 1);
    args[2] = data.string();
    exec_ok(args);
  }
  SECTION("a missing data folder") {
    std::vector<std::string> args = train_args(dir / "run_missing", 2);
    args[2] = (dir / "no_such_folder").string();
    expect_failure(args, 1, {"no_such_folder"});
  }
}

TEST_CASE("bad checkpoints: truncated, bit-flipped, another version, another model, not a checkpoint", "[reliability]") {
  const fs::path dir = temp_dir("checkpoint");
  const std::string good = slurp(tiny_model() / "checkpoint.bin");
  const std::string ref = (dir / "pose.npy").string();
  spit(ref, good_pose_npy());
  const std::string out = (dir / "out.npy").string();

  nn::Checkpoint other;
  other.kind = "some-other-model";
  other.config = "x=1\n";
  std::string flipped = good;
  flipped[flipped.size() / 2] ^= 0x10;
  std::string v2 = good;
  v2[8] = 2;
  struct Case {
    const char* name;
    std::string bytes;
    const char* problem;
  };
  const std::vector<Case> cases{
      {"truncated", good.substr(0, good.size() / 3), "truncated"},
      {"truncated_header", good.substr(0, 12), "truncated"},
      {"bitflip", flipped, "checksum mismatch"},
      {"version", v2, "format version 2"},
      {"other_kind", nn::serialize_checkpoint(other), "not a SUHMo checkpoint (kind 'some-other-model')"},
      {"not_a_checkpoint", good_pose_npy(), "bad magic"},
      {"empty", "", "bad magic"},
  };
  for (const Case& c : cases) {
    DYNAMIC_SECTION(c.name) {
      const fs::path run = dir / c.name;
      fs::create_directories(run);
      spit(run / "checkpoint.bin", c.bytes);
      const std::string ck = (run / "checkpoint.bin").string();
      expect_failure({"generate", "--model", run.string(), "--reference", ref, "--out", out, "--frames", "4"}, 1,
                     {ck, c.problem});
      CHECK(!fs::exists(out));
      // --resume refuses it too, and leaves it alone (it is the user's only copy).
      expect_failure(resume_args(run, 4), 1, {ck});
      CHECK(slurp(run / "checkpoint.bin") == c.bytes);
    }
  }
  SECTION("a model with another configuration cannot be resumed with a different shape") {
    // A checkpoint whose stored generator does not match its own config (shapes differ).
    nn::Checkpoint c = nn::load_checkpoint((tiny_model() / "checkpoint.bin").string());
    std::string cfg = c.config;
    cfg.replace(cfg.find("hidden=16"), 9, "hidden=18");
    c.config = cfg;
    const fs::path run = dir / "mismatch";
    fs::create_directories(run);
    nn::save_checkpoint((run / "checkpoint.bin").string(), c);
    expect_failure({"generate", "--model", run.string(), "--reference", ref, "--out", out}, 1, {"shape"});
  }
}

TEST_CASE("bad flags: unknown, out of range, odd batch, zero frames; exit 2 naming the flag", "[reliability]") {
  const fs::path dir = temp_dir("flags");
  const std::string model = tiny_model().string();
  const std::string ref = (dir / "pose.npy").string();
  spit(ref, good_pose_npy());
  const std::string out = (dir / "out.npy").string();
  const fs::path run = dir / "run";
  auto train = [&](std::vector<std::string> extra) { return with_flags(train_args(run, 2), extra); };
  auto generate = [&](std::vector<std::string> extra) {
    std::vector<std::string> a{"generate", "--model", model, "--reference", ref, "--out", out};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  expect_failure({"no-such-command"}, 2, {"unknown command 'no-such-command'"});
  expect_failure(train({"--no-such-flag"}), 2, {"no-such-flag"});
  expect_failure(train({"stray"}), 2, {"unexpected argument 'stray'"});
  expect_failure(train({"--batch", "5"}), 2, {"--batch must be even"});
  expect_failure(train({"--batch", "0"}), 2, {"--batch"});
  expect_failure(train({"--hidden", "1"}), 2, {"hidden must be in [2, 8192]"});
  expect_failure(train({"--hidden", "many"}), 2, {"--hidden must be an integer", "many"});
  expect_failure(train({"--iters", "0"}), 2, {"--iters"});
  expect_failure(train({"--lr-g", "5"}), 2, {"--lr-g"});
  expect_failure(train({"--threads", "-1"}), 2, {"--threads"});
  expect_failure(train({"--checkpoint-every", "0"}), 2, {"--checkpoint-every"});
  expect_failure(train({"--variant", "cnn"}), 2, {"variant"});
  expect_failure(train({"--time-budget", "-1"}), 2, {"--time-budget"});
  expect_failure(train({"--lambda-speed", "-1"}), 2, {"--lambda-speed"});
  expect_failure(train({"--variant", "actor", "--kl-weight", "-1"}), 2, {"--kl-weight"});
  expect_failure(train({"--variant", "hitdvae", "--burn-in", "10"}), 2, {"--burn-in", "actor and hitdvae"});
  expect_failure(train({"--variant", "actor", "--d-variant", "hitdvae"}), 2, {"--d-variant"});
  expect_failure(train({"--lambda-travel", "1", "--travel-lag", "500"}), 2, {"--travel-lag must be at most pred_len"});
  expect_failure(train({"--lambda-spread", "1", "--noise-dim", "0"}), 2, {"--lambda-spread needs noise_dim > 0"});
  expect_failure(train({"--d-steps", "0"}), 2, {"--d-steps"});
  expect_failure(train({"--adversarial=false", "--d-steps", "2"}), 2, {"--d-steps needs the discriminators"});
  expect_failure(train({"--expected-shape-reversion=false", "--reversion-room"}), 2, {"--reversion-room needs expected_shape_reversion"});
  expect_failure(train({"--variant", "actor", "--noise-dim", "4"}), 2, {"--noise-dim", "variational"});
  CHECK(!fs::exists(run));  // nothing was created by a refused command
  // A resumed run keeps its configuration: a training flag is refused, not silently ignored.
  for (const char* flag : {"--lambda-l2", "--lambda-speed", "--clip"}) {
    std::vector<std::string> a = resume_args(tiny_model(), 4);
    a.insert(a.end(), {flag, "0.5"});
    expect_failure(a, 2, {flag, "cannot change on --resume"});
  }
  expect_failure(generate({"--frames", "0"}), 2, {"--frames must be in"});
  expect_failure(generate({"--samples", "0"}), 2, {"--samples must be in"});
  expect_failure(generate({"--frame", "5"}), 2, {"--frame 5 is outside"});
  expect_failure({"generate", "--model", model, "--reference", ref, "--out", (dir / "out.txt").string()}, 2,
                 {"--out must end in .npy"});
  expect_failure({"generate", "--reference", ref, "--out", out}, 2, {"--model is required"});
  expect_failure({"synth", "--out", (dir / "s").string(), "--frames", "0"}, 2, {"frames"});
  expect_failure({"synth", "--out", (dir / "s").string(), "--clips", "0"}, 2, {"clips"});
  expect_failure({"synth", "--out", (dir / "s").string(), "--width", "-5"}, 2, {"width"});
  expect_failure({"render", "--input", ref, "--out", (dir / "r.png").string(), "--size", "2"}, 2, {"--size"});
  expect_failure({"render", "--input", ref, "--out", (dir / "r.png").string(), "--frames", "3:1"}, 2, {"--frames"});
  expect_failure({"render", "--input", ref, "--out", (dir / "r.bmp").string()}, 2, {"unknown extension"});
  // cxxopts' own errors name the flag; a repeated flag or a hexadecimal number is not taken silently.
  expect_failure(generate({"--frames", "abc"}), 2, {"--frames: 'abc' is not a valid value"});
  expect_failure(generate({"--frames", "0x10"}), 2, {"--frames '0x10': write numbers in decimal"});
  expect_failure(generate({"--frames", "5", "--frames", "6"}), 2, {"--frames is given more than once"});
  expect_failure({"synth", "--out", (dir / "s").string(), "--test-clips", "-1"}, 2, {"--test-clips must be in"});
  expect_failure({"bench", "--threads", "10000"}, 2, {"--threads must be in [1, 256]"});
  expect_failure({"eval", "--generated", ref, "--samples", "7"}, 2, {"--samples is the number of sequences --model generates"});
  CHECK(!fs::exists(out));
}

TEST_CASE("regressions from fuzzing: out-of-range numbers in a checkpoint's train config are refused", "[reliability]") {
  const std::string good = models::TrainConfig{}.to_text();
  CHECK_NOTHROW(models::TrainConfig::parse(good));
  CHECK(models::TrainConfig::parse(good).seed == models::TrainConfig{}.seed);
  for (const char* bad : {"1e300", "-1e300", "nan", "inf", "2.5", "4294967298"}) {
    INFO(bad);
    std::string text = good;
    text.replace(text.find("batch=32"), 8, std::string("batch=") + bad);
    CHECK_THROWS_AS(models::TrainConfig::parse(text), std::invalid_argument);  // was UB in static_cast<int>
  }
  std::string seed = good;
  seed.replace(seed.find("seed=1"), 6, "seed=18446744073709551615");
  CHECK(models::TrainConfig::parse(seed).seed == 18446744073709551615ull);  // exact, not through a double
  seed.replace(seed.find("seed="), std::string::npos, "seed=-3\n");
  CHECK_THROWS_AS(models::TrainConfig::parse(seed), std::invalid_argument);
}
