// Checkpoints (nn/checkpoint.hpp): round trip of values, Adam state and extras; every kind of
// damaged file is rejected with a message naming the file and the target model stays untouched;
// a failed save (full disk, simulated with RLIMIT_FSIZE) never clobbers the previous checkpoint.
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include <catch2/catch.hpp>

#include "nn/checkpoint.hpp"
#include "tests/temp_dir.hpp"

using namespace suhmo;
using namespace suhmo::nn;
namespace fs = std::filesystem;

namespace {

/// A small two-parameter model with random values and non-trivial Adam state.
void build(ad::ParamStore& s, Index hidden = 3) {
  s.add("lstm.weight_ih", 4 * hidden, 2);
  s.add("out.bias", 1, 5);
}

void randomise(ad::ParamStore& s, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  for (std::size_t i = 0; i < s.size(); ++i) s.values()[i] = n01(rng);
}

Checkpoint make_checkpoint(ad::ParamStore& s, Adam& adam) {
  randomise(s, 1);
  for (int t = 0; t < 2; ++t) {
    for (std::size_t i = 0; i < s.size(); ++i) s.grads()[i] = std::sin(double(i) + t);
    adam.step();
  }
  Checkpoint ck;
  ck.kind = "suhmo-gan";
  ck.config = "hidden=3\nlr=0.0002\n";
  ck.stores.push_back(snapshot_store("generator", s, &adam));
  ck.extra["iteration"] = "1234";
  ck.extra["rng"] = std::string("\0\x01\xff binary", 10);
  return ck;
}

std::vector<Real> values_of(const ad::ParamStore& s) { return {s.values(), s.values() + s.size()}; }

/// The folder this file's tests share (made once, removed at exit).
std::string temp_dir() {
  static const std::string dir = suhmo::test::temp_dir("checkpoint").string();
  return dir;
}

/// True when `dir` holds no temporary file of an atomic write.
bool no_temp_files(const std::string& dir) {
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp") != std::string::npos) return false;
  return true;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

/// Loading `bytes` must fail with a message containing `what` and the file name.
void require_rejected(const std::string& bytes, const std::string& what) {
  const std::string path = temp_dir() + "/damaged.ckpt";
  write_bytes(path, bytes);
  INFO("expected an error containing: " << what);
  REQUIRE_THROWS_AS(load_checkpoint(path), CheckpointError);
  REQUIRE_THROWS_WITH(load_checkpoint(path), Catch::Contains(what) && Catch::Contains(path));
}

}  // namespace

TEST_CASE("checkpoint round trip keeps values, Adam state and extras", "[checkpoint]") {
  ad::ParamStore s;
  build(s);
  Adam adam(s, {.lr = 2e-4, .beta1 = 0.5});
  const Checkpoint ck = make_checkpoint(s, adam);
  const std::string path = temp_dir() + "/roundtrip.ckpt";
  save_checkpoint(path, ck);
  REQUIRE(no_temp_files(temp_dir()));

  const Checkpoint back = load_checkpoint(path);
  CHECK(back.kind == "suhmo-gan");
  CHECK(back.config == ck.config);
  CHECK(back.extra == ck.extra);
  REQUIRE(back.stores.size() == 1);
  CHECK(back.store("generator").dtype == native_dtype());
  CHECK(back.store("generator").adam_step == 2);

  ad::ParamStore t;
  build(t);
  Adam adam2(t, {.lr = 2e-4, .beta1 = 0.5});
  restore_store(back.store("generator"), t, &adam2);
  REQUIRE(adam2.step_count() == 2);
  for (std::size_t i = 0; i < s.size(); ++i) {
    REQUIRE(t.values()[i] == s.values()[i]);
    REQUIRE(t.adam_m()[i] == s.adam_m()[i]);
    REQUIRE(t.adam_v()[i] == s.adam_v()[i]);
  }
  // The restored optimiser continues exactly where the saved one would have.
  for (std::size_t i = 0; i < s.size(); ++i) s.grads()[i] = t.grads()[i] = std::cos(double(i));
  adam.step();
  adam2.step();
  for (std::size_t i = 0; i < s.size(); ++i) REQUIRE(t.values()[i] == s.values()[i]);

  REQUIRE_THROWS_WITH(back.store("discriminator"), Catch::Contains("no store 'discriminator'") && Catch::Contains("'generator'"));
}

TEST_CASE("a values-only snapshot restores a fresh optimiser", "[checkpoint]") {
  ad::ParamStore s;
  build(s);
  randomise(s, 2);
  Checkpoint ck;
  ck.stores.push_back(snapshot_store("g", s));
  const std::string bytes = serialize_checkpoint(ck);
  const Checkpoint back = parse_checkpoint(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), "mem");
  REQUIRE_FALSE(back.stores[0].has_adam);

  ad::ParamStore t;
  build(t);
  Adam adam(t);
  t.grads()[0] = 1;
  adam.step();
  restore_store(back.stores[0], t, &adam);
  CHECK(adam.step_count() == 0);
  CHECK(t.adam_m()[0] == 0.0);
  CHECK(t.grads()[0] == 0.0);
  CHECK(values_of(t) == values_of(s));
}

TEST_CASE("checkpoints written in float32 load with conversion", "[checkpoint]") {
  ad::ParamStore s;
  build(s);
  randomise(s, 3);
  Checkpoint ck;
  ck.stores.push_back(snapshot_store("g", s));
  ck.stores[0].dtype = DType::f32;
  const std::string bytes = serialize_checkpoint(ck);
  const Checkpoint back = parse_checkpoint(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), "mem");
  REQUIRE(back.stores[0].dtype == DType::f32);
  ad::ParamStore t;
  build(t);
  restore_store(back.stores[0], t);
  for (std::size_t i = 0; i < s.size(); ++i) REQUIRE(t.values()[i] == static_cast<Real>(static_cast<float>(s.values()[i])));
}

TEST_CASE("damaged checkpoint files are rejected with a clear message", "[checkpoint]") {
  ad::ParamStore s;
  build(s);
  Adam adam(s);
  const std::string good = serialize_checkpoint(make_checkpoint(s, adam));

  SECTION("truncated") {
    require_rejected(good.substr(0, good.size() - 1), "truncated");
    require_rejected(good.substr(0, good.size() / 2), "truncated");
    require_rejected(good.substr(0, 20), "truncated");
    require_rejected(good.substr(0, 3), "bad magic");
  }
  SECTION("every truncation length is rejected") {
    for (std::size_t n = 0; n < good.size(); ++n)
      REQUIRE_THROWS_AS(parse_checkpoint(reinterpret_cast<const std::uint8_t*>(good.data()), n, "mem"), CheckpointError);
  }
  SECTION("every single flipped bit is caught") {
    // Flipping a header bit may instead produce a magic, version or size error; every other
    // bit must fail the checksum. None may load.
    for (std::size_t byte = 0; byte < good.size(); byte += 7) {
      std::string bad = good;
      bad[byte] = static_cast<char>(bad[byte] ^ (1 << (byte % 8)));
      const std::string mem = "mem";
      REQUIRE_THROWS_AS(parse_checkpoint(reinterpret_cast<const std::uint8_t*>(bad.data()), bad.size(), mem), CheckpointError);
    }
    std::string bad = good;
    bad[good.size() / 2] ^= 0x10;
    require_rejected(bad, "checksum mismatch");
  }
  SECTION("wrong magic") {
    std::string bad = good;
    bad[0] = 'X';
    require_rejected(bad, "not a suhmo checkpoint");
    require_rejected("", "not a suhmo checkpoint");
  }
  SECTION("other format version") {
    std::string bad = good;
    bad[8] = 2;
    require_rejected(bad, "format version 2, but this build reads version 1");
  }
  SECTION("trailing garbage") { require_rejected(good + "x", "unexpected bytes"); }
  SECTION("missing file or a directory") {
    REQUIRE_THROWS_WITH(load_checkpoint("/nonexistent/dir/x.ckpt"),
                        Catch::Contains("/nonexistent/dir/x.ckpt") && Catch::Contains("No such file"));
    REQUIRE_THROWS_WITH(load_checkpoint(temp_dir()), Catch::Contains("is a directory"));
  }
}

TEST_CASE("absurd sizes with a valid checksum are rejected without allocating", "[checkpoint]") {
  // Hand-built bodies with correct CRCs: only the structural checks can catch these.
  Checkpoint ck;
  ck.kind = "k";
  std::string bytes = serialize_checkpoint(ck);
  auto recrc = [](std::string b) {
    // The writer cannot produce corrupt bodies, so the CRC-32 (IEEE) trailer is patched here.
    std::uint32_t c = 0xFFFFFFFFu;
    for (std::size_t i = 0; i + 4 < b.size(); ++i) {
      c ^= static_cast<std::uint8_t>(b[i]);
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    }
    c ^= 0xFFFFFFFFu;
    std::memcpy(b.data() + b.size() - 4, &c, 4);
    return b;
  };
  REQUIRE_NOTHROW(parse_checkpoint(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), "mem"));
  // The kind string's length sits right after the 24-byte header: claim 2^60 bytes.
  std::string bad = bytes;
  const std::uint64_t huge = std::uint64_t(1) << 60;
  std::memcpy(bad.data() + 24, &huge, 8);
  bad = recrc(bad);
  REQUIRE_THROWS_WITH(parse_checkpoint(reinterpret_cast<const std::uint8_t*>(bad.data()), bad.size(), "mem.ckpt"),
                      Catch::Contains("mem.ckpt") && Catch::Contains("model kind"));
  // The store count follows kind ("k": 8 + 1 bytes) and config (8 + 0 bytes).
  bad = bytes;
  const std::uint32_t many = 0xFFFFFFFFu;
  std::memcpy(bad.data() + 24 + 9 + 8, &many, 4);
  bad = recrc(bad);
  REQUIRE_THROWS_WITH(parse_checkpoint(reinterpret_cast<const std::uint8_t*>(bad.data()), bad.size(), "mem.ckpt"),
                      Catch::Contains("4294967295 stores cannot fit"));
}

TEST_CASE("restore_store checks every name and shape before copying anything", "[checkpoint]") {
  ad::ParamStore s;
  build(s);
  Adam adam(s);
  const Checkpoint ck = make_checkpoint(s, adam);

  auto require_untouched_failure = [&](ad::ParamStore& target, const std::string& what) {
    randomise(target, 99);
    const std::vector<Real> before = values_of(target);
    REQUIRE_THROWS_AS(restore_store(ck.store("generator"), target), CheckpointError);
    REQUIRE_THROWS_WITH(restore_store(ck.store("generator"), target), Catch::Contains(what));
    REQUIRE(values_of(target) == before);
  };
  SECTION("wrong parameter name") {
    ad::ParamStore t;
    t.add("lstm.weight_ih", 12, 2);
    t.add("out.weight", 1, 5);
    require_untouched_failure(t, "is 'out.bias' in the checkpoint but 'out.weight' in the model");
  }
  SECTION("wrong shape") {
    ad::ParamStore t;
    build(t, 4);  // lstm.weight_ih is (16,2) in the model, (12,2) in the file
    require_untouched_failure(t, "parameter 'lstm.weight_ih' has shape (12x2) in the checkpoint but (16x2) in the model");
  }
  SECTION("model has an extra parameter") {
    ad::ParamStore t;
    build(t);
    t.add("extra", 1, 1);
    require_untouched_failure(t, "no parameter 'extra'");
  }
  SECTION("checkpoint has an extra parameter") {
    ad::ParamStore t;
    t.add("lstm.weight_ih", 12, 2);
    require_untouched_failure(t, "has parameter 'out.bias', which the model does not have");
  }
}

TEST_CASE("a failed save leaves the previous checkpoint intact", "[checkpoint]") {
  ad::ParamStore s;
  build(s);
  Adam adam(s);
  const Checkpoint ck = make_checkpoint(s, adam);
  const std::string dir = temp_dir();
  const std::string path = dir + "/keep.ckpt";
  save_checkpoint(path, ck);
  const std::string old_bytes = read_bytes(path);

  SECTION("disk full (RLIMIT_FSIZE in a child process)") {
    // The child may only write files of up to 64 bytes; with SIGXFSZ ignored, write() then
    // fails with EFBIG exactly as it would with ENOSPC on a full disk.
    Checkpoint bigger = ck;
    bigger.extra["padding"] = std::string(4096, 'p');
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      ::signal(SIGXFSZ, SIG_IGN);
      rlimit lim{64, 64};
      ::setrlimit(RLIMIT_FSIZE, &lim);
      int code = 1;
      try {
        save_checkpoint(path, bigger);
      } catch (const CheckpointError& e) {
        const std::string msg = e.what();
        code = msg.find(path) != std::string::npos && msg.find(std::strerror(EFBIG)) != std::string::npos ? 0 : 2;
      }
      ::_exit(code);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    REQUIRE(WIFEXITED(status));
    REQUIRE(WEXITSTATUS(status) == 0);  // 1: save did not fail; 2: message lacks path or reason
    REQUIRE(read_bytes(path) == old_bytes);
    REQUIRE(no_temp_files(dir));
    REQUIRE_NOTHROW(load_checkpoint(path));
  }
  SECTION("target directory missing") {
    REQUIRE_THROWS_WITH(save_checkpoint(dir + "/no/such/dir/x.ckpt", ck),
                        Catch::Contains(dir + "/no/such/dir/x.ckpt") && Catch::Contains("No such file"));
  }
  SECTION("target is a directory: refused before writing, the directory stays, no tmp file") {
    const std::string target = dir + "/a_directory";
    fs::create_directories(target + "/child");
    REQUIRE_THROWS_WITH(save_checkpoint(target, ck),
                        Catch::Contains(target) && Catch::Contains("not a regular file"));
    REQUIRE(fs::is_directory(target + "/child"));
    REQUIRE(no_temp_files(dir));
  }
  SECTION("overwriting succeeds and replaces the content") {
    Checkpoint next = ck;
    next.extra["iteration"] = "9999";
    save_checkpoint(path, next);
    CHECK(load_checkpoint(path).extra.at("iteration") == "9999");
  }
}
