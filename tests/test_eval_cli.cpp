// End-to-end tests of `suhmo eval` (metrics/evaluation.hpp): a tiny model trained for 3
// iterations on `suhmo synth` data is evaluated into valid JSON with the expected keys;
// --generated scores a static sequence worse on FMD than the real test windows themselves; bad
// flags and inputs exit non-zero. Runs the built binary (SUHMO_BINARY) in a temp directory.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "data/dataset.hpp"
#include "data/npy.hpp"
#include "metrics/features.hpp"

using namespace suhmo;
namespace fs = std::filesystem;

namespace {

// ---- a minimal JSON reader: enough to check syntax and look values up ------------------------
struct Json {
  enum Kind { Null, Bool, Number, String, Array, Object } kind = Null;
  double number = 0;
  std::string text;
  std::vector<Json> items;
  std::map<std::string, Json> fields;
  const Json& at(const std::string& key) const {
    auto it = fields.find(key);
    if (kind != Object || it == fields.end()) throw std::runtime_error("JSON: no key '" + key + "'");
    return it->second;
  }
  bool has(const std::string& key) const { return kind == Object && fields.count(key) > 0; }
};

class JsonParser {
 public:
  explicit JsonParser(const std::string& s) : s_(s) {}
  Json parse() {
    Json v = value();
    ws();
    if (i_ != s_.size()) fail("trailing characters");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& m) { throw std::runtime_error("JSON: " + m + " at offset " + std::to_string(i_)); }
  void ws() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  void expect(char c) {
    ws();
    if (i_ >= s_.size() || s_[i_] != c) fail(std::string("expected '") + c + "'");
    ++i_;
  }
  std::string string_body() {
    expect('"');
    std::string out;
    while (i_ < s_.size() && s_[i_] != '"') {
      if (s_[i_] == '\\') {
        ++i_;
        if (i_ >= s_.size()) fail("bad escape");
        if (s_[i_] == 'u') i_ += 4;
        else out += s_[i_];
        ++i_;
      } else {
        out += s_[i_++];
      }
    }
    if (i_ >= s_.size()) fail("unterminated string");
    ++i_;
    return out;
  }
  Json value() {
    ws();
    if (i_ >= s_.size()) fail("unexpected end");
    Json v;
    const char c = s_[i_];
    if (c == '{') {
      v.kind = Json::Object;
      ++i_;
      ws();
      if (s_[i_] == '}') return ++i_, v;
      for (;;) {
        std::string k = string_body();
        expect(':');
        if (v.fields.count(k)) fail("duplicate key " + k);
        v.fields[k] = value();
        ws();
        if (s_[i_] == ',') { ++i_; continue; }
        expect('}');
        return v;
      }
    }
    if (c == '[') {
      v.kind = Json::Array;
      ++i_;
      ws();
      if (s_[i_] == ']') return ++i_, v;
      for (;;) {
        v.items.push_back(value());
        ws();
        if (s_[i_] == ',') { ++i_; continue; }
        expect(']');
        return v;
      }
    }
    if (c == '"') {
      v.kind = Json::String;
      v.text = string_body();
      return v;
    }
    for (const char* word : {"null", "true", "false"})
      if (s_.compare(i_, std::strlen(word), word) == 0) {
        i_ += std::strlen(word);
        v.kind = word[0] == 'n' ? Json::Null : Json::Bool;
        return v;
      }
    std::size_t used = 0;
    try {
      v.number = std::stod(s_.substr(i_, 40), &used);
    } catch (const std::exception&) {
      fail("bad value");
    }
    i_ += used;
    v.kind = Json::Number;
    return v;
  }
  const std::string& s_;
  std::size_t i_ = 0;
};

Json read_json(const fs::path& p) {
  std::ifstream in(p);
  REQUIRE(in.good());
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  return JsonParser(text).parse();
}

// ---- the shared fixture: synthetic data and a 3-iteration model -----------------------------
int run_suhmo(const std::string& args, const std::string& log = "/dev/null") {
  const std::string cmd = std::string(SUHMO_BINARY) + " " + args + " >" + log + " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct Fixture {
  fs::path dir, data, run;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.dir = fs::temp_directory_path() / ("suhmo_test_eval_" + std::to_string(::getpid()));
    fs::remove_all(x.dir);
    fs::create_directories(x.dir);
    x.data = x.dir / "data";
    x.run = x.dir / "run";
    REQUIRE(run_suhmo("synth --out " + x.data.string() + " --clips 6 --frames 240 --test-clips 2 --seed 3") == 0);
    REQUIRE(run_suhmo("train --data " + x.data.string() + " --out " + x.run.string() +
                      " --hidden 16 --batch 4 --iters 3 --threads 1 --quiet") == 0);
    return x;
  }();
  return f;
}

std::string base(const Fixture& f) { return "eval --data " + f.data.string() + " --threads 1 "; }

std::vector<TrackMatrix> test_tracks(const Fixture& f) {
  std::vector<TrackMatrix> out;
  for (const Track& t : data::load_dataset(f.data.string(), "test")) out.push_back(t.frames);
  return out;
}

void write_sequences(const fs::path& path, const std::vector<TrackMatrix>& seqs) {
  std::vector<double> buf;
  for (const TrackMatrix& s : seqs)
    for (Eigen::Index t = 0; t < s.rows(); ++t)
      for (int i = 0; i < kFrameDim; ++i) buf.push_back(s(t, i));
  data::write_npy(path.string(), {seqs.size(), static_cast<std::size_t>(seqs[0].rows()), 68, 2}, buf.data());
}

double score(const Json& j, int horizon_index, const std::string& key) {
  const Json& v = j.at("horizons").items.at(static_cast<std::size_t>(horizon_index)).at("scores").at(key);
  REQUIRE(v.kind == Json::Number);
  return v.number;
}

}  // namespace

TEST_CASE("eval: a tiny trained model gives valid JSON with the expected keys", "[eval][slow]") {
  const Fixture& f = fixture();
  const fs::path out = f.dir / "model.json";
  const std::string log = (f.dir / "model.log").string();
  REQUIRE(run_suhmo(base(f) + "--model " + f.run.string() + " --frames 40,80 --samples 2 --max-references 6 "
                    "--drift-references 2 --drift-frames 120 --json " + out.string(), log) == 0);
  const Json j = read_json(out);
  for (const char* k : {"format", "metric_names", "source", "data", "protocol", "horizons", "drift", "anchors", "seconds"})
    CHECK(j.has(k));
  CHECK(j.at("source").at("kind").text == "model");
  CHECK(j.at("source").at("iteration").number == 3);
  // The names say what the metrics are analogues of.
  CHECK(j.at("metric_names").at("FLD").text.find("FID") != std::string::npos);
  CHECK(j.at("metric_names").at("FMD_tau").text.find("FVD") != std::string::npos);
  CHECK(j.at("metric_names").at("t-FMD_40").text.find("t-FID") != std::string::npos);
  const Json& hs = j.at("horizons");
  REQUIRE(hs.items.size() == 2);
  CHECK(hs.items[0].at("frames").number == 40);
  CHECK(hs.items[1].at("frames").number == 80);
  for (int h = 0; h < 2; ++h) {
    const Json& item = hs.items[static_cast<std::size_t>(h)];
    CHECK(item.at("windows").number == 6);
    for (const char* k : {"FLD", "FMD_10", "FMD_20", "FMD_40", "t-FMD_40", "speed_ratio", "static_share", "KMD_40_se",
                          "implausible_share"}) {
      INFO(k);
      CHECK(score(j, h, k) >= 0);
    }
    for (const char* k : {"KMD_10", "KMD_20", "KMD_40"}) CHECK(item.at("scores").has(k));
    CHECK(item.at("diversity").has("ratio"));
    for (const char* a : {"static-reference", "real-train", "slowed-train"}) {
      INFO(a);
      CHECK(item.at("protocol_anchors").has(a));
      CHECK(item.at("protocol_anchors").at(a).has("KMD_40"));
      CHECK(item.at("protocol_anchors").at(a).has("implausible_share"));
    }
  }
  CHECK(j.at("drift").at("fld").items.size() == 3);  // 120 frames = 3 blocks of 40
  CHECK(j.at("drift").at("implausible_share").items.size() == 3);
  CHECK(j.at("metric_names").has("KMD_tau"));
  for (const char* k : {"real", "static", "noise", "reversed", "doubled", "slowed", "jittered", "drifting", "frozen"}) {
    INFO(k);
    CHECK(j.at("anchors").has(k));
  }
  CHECK(j.at("protocol").at("references").number == 6);
}

TEST_CASE("eval --generated: a static sequence scores worse on FMD than the real test windows", "[eval][slow]") {
  const Fixture& f = fixture();
  // The real test windows of the protocol (41 frames at stride 20), and each one's first frame repeated.
  const auto windows = metrics::cut_windows(test_tracks(f), 41, 20);
  REQUIRE(windows.size() >= 4);
  std::vector<TrackMatrix> still;
  for (const TrackMatrix& w : windows) still.emplace_back(w.row(0).replicate(41, 1));
  write_sequences(f.dir / "real.npy", windows);
  write_sequences(f.dir / "static.npy", still);
  const std::string common = base(f) + "--no-anchors --drift-references 0 ";
  REQUIRE(run_suhmo(common + "--generated " + (f.dir / "real.npy").string() + " --json " + (f.dir / "real.json").string()) == 0);
  REQUIRE(run_suhmo(common + "--generated " + (f.dir / "static.npy").string() + " --json " + (f.dir / "static.json").string()) == 0);
  const Json real = read_json(f.dir / "real.json"), stat = read_json(f.dir / "static.json");
  CHECK(real.at("source").at("kind").text == "generated");
  CHECK(real.at("horizons").items.at(0).at("frames").number == 40);
  for (const char* k : {"FMD_10", "FMD_20", "FMD_40", "t-FMD_40"}) {
    INFO(k << ": real " << score(real, 0, k) << " static " << score(stat, 0, k));
    CHECK(score(stat, 0, k) > score(real, 0, k) + 1.0);
  }
  // The real windows scored against themselves are the floor.
  CHECK(score(real, 0, "FMD_40") < 1e-6);
  CHECK(score(stat, 0, "static_share") == 1.0);
  CHECK(score(real, 0, "speed_ratio") == Approx(1.0));
}

TEST_CASE("eval: bad flags and inputs exit non-zero", "[eval][slow]") {
  const fs::path dir = fs::temp_directory_path() / ("suhmo_test_eval_flags_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path data = dir / "data";
  REQUIRE(run_suhmo("synth --out " + data.string() + " --clips 3 --frames 120 --test-clips 1") == 0);
  std::vector<double> bad(2 * 50 * 10, 1.0);
  data::write_npy((dir / "bad_shape.npy").string(), {2, 50, 10}, bad.data());
  std::vector<double> short_seq(2 * 20 * 136, 1.0);
  data::write_npy((dir / "short.npy").string(), {2, 20, 68, 2}, short_seq.data());
  std::vector<double> ok_seq(2 * 41 * 136, 1.0);
  for (std::size_t i = 0; i < ok_seq.size(); ++i) ok_seq[i] = 100 + static_cast<double>(i % 977) * 0.1;
  data::write_npy((dir / "ok.npy").string(), {2, 41, 68, 2}, ok_seq.data());
  const std::string d = " --data " + data.string();
  const std::string g = " --generated " + (dir / "ok.npy").string();
  // A run directory without a checkpoint: flag errors must be reported (exit 2, usage) before the
  // model is even looked at (which would fail with exit 1).
  const std::string m = " --model " + dir.string();
  struct Case {
    std::string args;
    int code;
  };
  const std::vector<Case> cases = {
      {"eval" + d, 2},                                                  // neither --model nor --generated
      {"eval" + m + g + d, 2},                                          // both
      {"eval" + g + " --data synthetic", 2},                            // not a folder: eval needs real splits
      {"eval" + g + " --data " + (dir / "nope").string(), 2},           // missing data dir
      {"eval" + m + d + " --frames 30", 2},                             // horizon < 40
      {"eval" + m + d + " --frames 40,x", 2},                           // not a number
      {"eval" + m + d + " --frames 40,40", 2},                          // duplicate
      {"eval" + m + d + " --frames ''", 2},
      {"eval" + m + d + " --samples 0", 2},
      {"eval" + m + d + " --stride 0", 2},
      {"eval" + m + d + " --max-references 1", 2},
      {"eval" + m + d + " --drift-frames 10", 2},
      {"eval" + m + d + " --split train", 2},                           // scoring on the fitting split
      {"eval" + m + d + " --json " + (dir / "no/such/dir/x.json").string(), 2},
      {"eval" + m + d + " --bogus", 2},
      {"eval" + m + d + " stray", 2},
      {"eval" + g + d + " --frames 80", 2},                             // the file has 41 frames
      {"eval" + m + d, 1},                                              // no checkpoint
      {"eval --model " + (dir / "no_run").string() + d, 1},
      {"eval --generated " + (dir / "bad_shape.npy").string() + d, 1},  // wrong shape
      {"eval --generated " + (dir / "short.npy").string() + d, 1},      // 20 frames < 41
      {"eval --generated " + (dir / "missing.npy").string() + d, 1},    // missing file
      {"eval" + g + d + " --split nosuch", 1},                          // unknown split
  };
  for (const Case& c : cases) {
    INFO(c.args);
    CHECK(run_suhmo(c.args) == c.code);
  }
  fs::remove_all(dir);
}
