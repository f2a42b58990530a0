// The run's data and its snapshot selection, end to end through the CLI: where the default
// dataset is found, the validation split's errors, validation.csv and RUNDIR/best, the shared
// --checkpoint resolver of generate/eval/animate, and that scoring leaves training untouched.
// Tiny runs (hidden 16, batch 4) on the 4-clip synthetic dataset of test_reliability_util.hpp.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <algorithm>
#include <cstdlib>
#include <sstream>

#include "test_reliability_util.hpp"

using namespace reliability;

namespace {

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

std::vector<std::string> lines_of(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

/// Field `column` of a CSV line ("" past its end).
std::string field(const std::string& line, std::size_t column) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  return column < f.size() ? f[column] : std::string();
}

/// The column called `name` in a CSV header line (fails the test when there is none).
std::size_t column_named(const std::string& header, const std::string& name) {
  for (std::size_t i = 0; !field(header, i).empty(); ++i)
    if (field(header, i) == name) return i;
  FAIL("no column " << name << " in " << header);
  return 0;
}

/// --help text with its line wrapping undone.
std::string unwrapped(const std::string& help) {
  std::string out;
  for (char c : help) {
    const bool space = c == ' ' || c == '\n';
    if (space && !out.empty() && out.back() == ' ') continue;
    out += space ? ' ' : c;
  }
  return out;
}

void expect_error(const std::vector<std::string>& args, int code, const std::vector<std::string>& words) {
  const Result r = exec_suhmo(args);
  std::string joined;
  for (const std::string& a : args) joined += a + " ";
  INFO("suhmo " << joined << "\nstderr: " << r.err);
  CHECK(r.code == code);
  for (const std::string& w : words) CHECK(contains(r.err, w));
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);  // one line
}

/// `args` with the flags of `extra` (flag, value pairs) set: a flag already there gets the new
/// value (a repeated flag is an error), others are appended.
std::vector<std::string> with(std::vector<std::string> args, const std::vector<std::string>& extra) {
  for (std::size_t i = 0; i + 1 < extra.size(); i += 2) {
    const auto it = std::find(args.begin(), args.end(), extra[i]);
    if (it != args.end() && it + 1 != args.end()) {
      *(it + 1) = extra[i + 1];
    } else {
      args.push_back(extra[i]);
      args.push_back(extra[i + 1]);
    }
  }
  return args;
}

struct ScopedEnv {
  std::string name;
  ScopedEnv(const std::string& n, const std::string& value) : name(n) { ::setenv(n.c_str(), value.c_str(), 1); }
  ~ScopedEnv() { ::unsetenv(name.c_str()); }
};

std::string reference_track() {
  for (const auto& e : fs::directory_iterator(fs::path(tiny_data()) / "test")) return e.path().string();
  return "";
}

/// stdout of a shell command.
std::string output_of(const std::string& command) {
  std::string out;
  FILE* p = ::popen(command.c_str(), "r");
  REQUIRE(p != nullptr);
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  ::pclose(p);
  return out;
}

/// A tiny run with snapshots at 2 and 4, trained once per test process.
const fs::path& selected_run() {
  static const fs::path run = [] {
    const fs::path r = temp_dir("selected") / "run";
    exec_ok(with(train_args(r, 4, 2), {"--keep-every", "2"}));
    return r;
  }();
  return run;
}

}  // namespace

TEST_CASE("data: train and eval find the bundled dataset, SUHMO_DATA overrides, --help says which", "[reliability][data]") {
  CHECK(contains(exec_ok({"train", "--help"}).out, "datasets/landmarks"));
  CHECK(contains(exec_ok({"eval", "--help"}).out, "datasets/landmarks"));
  {
    const ScopedEnv env("SUHMO_DATA", tiny_data());
    CHECK(contains(unwrapped(exec_ok({"train", "--help"}).out), "(SUHMO_DATA)"));
    const fs::path run = temp_dir("env_run") / "run";
    CHECK(contains(exec_ok({"train", "--out", run.string(), "--hidden", "16", "--batch", "4", "--pred-len", "8", "--iters", "1",
                            "--threads", "1", "--quiet"}).out,
                   "data " + tiny_data() + " [train] (SUHMO_DATA)"));
  }
  {
    const ScopedEnv env("SUHMO_DATA", "/nonexistent/suhmo-data");
    const fs::path run = temp_dir("env") / "run";
    expect_error({"train", "--out", run.string(), "--iters", "1"}, 1, {"SUHMO_DATA", "/nonexistent/suhmo-data"});
    CHECK_FALSE(fs::exists(run / "checkpoint.bin"));
  }
  // A binary with a datasets/landmarks folder next to its own folder (a copy of the tree, an
  // install) uses that one, whatever the working directory.
  const fs::path tree = temp_dir("tree");
  fs::create_directories(tree / "build");
  fs::copy_file(SUHMO_BINARY, tree / "build" / "suhmo");
  fs::create_directories(tree / "datasets");
  fs::copy(tiny_data(), tree / "datasets" / "landmarks", fs::copy_options::recursive);
  const std::string out = output_of("cd / && " + (tree / "build" / "suhmo").string() + " train --out " + (tree / "run").string() +
                                    " --hidden 16 --batch 4 --pred-len 8 --iters 1 --threads 1 --quiet");
  CHECK(contains(out, "data " + (tree / "datasets" / "landmarks").string() + " [train] (bundled, next to " +
                          (tree / "build" / "suhmo").string() + ")"));
}

TEST_CASE("data: the run records its dataset; --resume continues on it and refuses another", "[reliability][data]") {
  const fs::path dir = temp_dir("resume_data");
  const fs::path other = dir / "other";
  fs::copy(tiny_data(), other, fs::copy_options::recursive);
  const fs::path run = dir / "run";
  exec_ok(train_args(run, 2));
  // No --data on resume: the recorded folder, not the default one.
  Result r = exec_ok({"train", "--resume", "--out", run.string(), "--iters", "3", "--threads", "1"});
  CHECK(contains(r.out, tiny_data()));
  exec_ok(resume_args(run, 4));  // the same folder named again
  expect_error({"train", "--resume", "--data", other.string(), "--out", run.string(), "--iters", "5"}, 2,
               {"--data " + other.string(), "differs", tiny_data()});
  expect_error({"train", "--resume", "--data", "synthetic", "--out", run.string(), "--iters", "5"}, 2, {"--data synthetic", "differs"});
  expect_error({"train", "--resume", "--out", run.string(), "--iters", "5", "--validation-share", "0.5"}, 2, {"--validation-share"});

  // The folder's content changed under a run: refused, naming the folder.
  const fs::path run2 = dir / "run2";
  exec_ok(with(train_args(run2, 1), {"--data", other.string()}));
  std::vector<fs::path> tracks;
  for (const auto& e : fs::directory_iterator(other / "train")) tracks.push_back(e.path());
  std::sort(tracks.begin(), tracks.end());
  REQUIRE(tracks.size() >= 2);
  fs::copy_file(tracks[0], tracks[1], fs::copy_options::overwrite_existing);
  expect_error({"train", "--resume", "--out", run2.string(), "--iters", "2"}, 1, {other.string(), "has changed"});

  // Asked for explicitly, both go on, and the run records the data it now trains on.
  r = exec_ok({"train", "--resume", "--resume-on-other-data", "--out", run2.string(), "--iters", "2", "--threads", "1"});
  CHECK(contains(r.out, "changed since the checkpoint"));
  exec_ok({"train", "--resume", "--out", run2.string(), "--iters", "3", "--threads", "1"});  // the new fingerprint is recorded
  r = exec_ok({"train", "--resume", "--resume-on-other-data", "--data", other.string(), "--out", run.string(), "--iters", "5",
               "--threads", "1"});
  CHECK(contains(r.out, "data " + other.string()));
  r = exec_ok({"train", "--resume", "--out", run.string(), "--iters", "6", "--threads", "1"});
  CHECK(contains(r.out, "data " + other.string()));
  expect_error({"train", "--resume-on-other-data", "--out", (dir / "run3").string(), "--iters", "1"}, 2, {"--resume-on-other-data needs --resume"});
}

TEST_CASE("validation split: bad shares and data without identities are refused before any output", "[reliability][data]") {
  const fs::path dir = temp_dir("split_errors");
  expect_error(with(train_args(dir / "a", 1), {"--validation-share", "0.9"}), 2, {"--validation-share 0.9", "leaving none"});
  expect_error(with(train_args(dir / "b", 1), {"--validation-share", "1"}), 2, {"--validation-share must be in [0, 1)"});
  CHECK_FALSE(fs::exists(dir / "a" / "checkpoint.bin"));
  // A manifest without an identity column: an explicit validation split is refused; the default
  // simply trains on everything.
  const fs::path anonymous = dir / "anonymous";
  fs::copy(tiny_data(), anonymous, fs::copy_options::recursive);
  std::string manifest = "file,split\n";
  for (const auto& e : fs::directory_iterator(anonymous / "train")) manifest += "train/" + e.path().filename().string() + ",train\n";
  spit(anonymous / "manifest.csv", manifest);
  expect_error(with(train_args(dir / "c", 1), {"--data", anonymous.string(), "--validation-share", "0.2"}), 1,
               {anonymous.string(), "'identity'"});
  CHECK_FALSE(fs::exists(dir / "c" / "checkpoint.bin"));
  exec_ok(with(train_args(dir / "d", 1), {"--data", anonymous.string()}));
}

TEST_CASE("selection: snapshots are scored into validation.csv and the best is RUNDIR/best", "[reliability][selection]") {
  const fs::path& run = selected_run();
  const std::string csv = slurp(run / "validation.csv");
  INFO(csv);
  const std::vector<std::string> lines = lines_of(csv);
  REQUIRE(lines.size() == 3);  // header + snapshots 2 and 4
  CHECK(lines[0].rfind("iteration,", 0) == 0);
  CHECK(contains(lines[0], ",selection,best"));
  CHECK(lines[1].rfind("2,", 0) == 0);
  CHECK(lines[2].rfind("4,", 0) == 0);
  CHECK(fs::exists(run / "best" / "checkpoint.bin"));
  // The row of snapshot 4 says whether it replaced snapshot 2.
  std::size_t best_column = 0;
  for (std::size_t c = 0; field(lines[0], c) != ""; ++c)
    if (field(lines[0], c) == "best") best_column = c;
  REQUIRE(best_column > 0);
  const std::string best_iteration = field(lines[2], best_column) == "1" ? "00000004" : "00000002";
  CHECK(slurp(run / "best" / "checkpoint.bin") == slurp(run / "snapshots" / best_iteration / "checkpoint.bin"));
  // The selected snapshot is never one the validation score ranks worse (lower selection is better).
  std::size_t selection_column = 0;
  for (std::size_t c = 0; field(lines[0], c) != ""; ++c)
    if (field(lines[0], c) == "selection") selection_column = c;
  REQUIRE(selection_column > 0);
  const double score_2 = std::stod(field(lines[1], selection_column)), score_4 = std::stod(field(lines[2], selection_column));
  CHECK((best_iteration == "00000004" ? score_4 < score_2 : score_2 <= score_4));

  // D's scores on real training and validation windows, one row per snapshot, all finite.
  const std::vector<std::string> d_lines = lines_of(slurp(run / "discriminator.csv"));
  REQUIRE(d_lines.size() == 3);
  CHECK(d_lines[0] == "iteration,frame_train,frame_validation,marginal_train,marginal_validation,joint_train,joint_validation");
  CHECK(d_lines[1].rfind("2,", 0) == 0);
  CHECK(d_lines[2].rfind("4,", 0) == 0);
  for (std::size_t c = 1; c <= 6; ++c) CHECK(std::isfinite(std::stod(field(d_lines[2], c))));
  CHECK(field(d_lines[1], 1) != field(d_lines[2], 1));  // D trained between the snapshots

  // generate: the default is best; last, best and an iteration can be named.
  const std::string ref = reference_track();
  const fs::path out = temp_dir("selected_out") / "g.npy";
  auto generate = [&](std::vector<std::string> extra) {
    return with({"generate", "--model", run.string(), "--reference", ref, "--frames", "3", "--samples", "1", "--out", out.string()}, extra);
  };
  CHECK(contains(exec_ok(generate({})).out, "checkpoint best"));
  CHECK(contains(exec_ok(generate({"--checkpoint", "last"})).out, run.string() + "/checkpoint.bin"));
  CHECK(contains(exec_ok(generate({"--checkpoint", "2"})).out, "snapshots/00000002"));
  CHECK(contains(exec_ok(generate({"--checkpoint", "best"})).out, "best/checkpoint.bin"));
  fs::remove(out);
  expect_error(generate({"--checkpoint", "3"}), 1, {"--checkpoint 3", "no snapshot at iteration 3", "00000002, 00000004"});
  expect_error(generate({"--checkpoint", "newest"}), 2, {"--checkpoint must be last, best or an iteration", "'newest'"});
  CHECK_FALSE(fs::exists(out));
  expect_error({"eval", "--model", run.string(), "--data", tiny_data(), "--checkpoint", "7"}, 1, {"no snapshot at iteration 7"});
}

TEST_CASE("selection: a run without snapshots has no selection; asking for one is an error", "[reliability][selection]") {
  const fs::path dir = temp_dir("no_snapshots");
  const fs::path run = dir / "run";
  exec_ok(train_args(run, 2));
  CHECK_FALSE(fs::exists(run / "validation.csv"));
  const std::string ref = reference_track();
  const fs::path out = dir / "g.npy";
  const std::vector<std::string> generate{"generate", "--model", run.string(), "--reference", ref, "--frames", "3", "--out", out.string()};
  CHECK(contains(exec_ok(generate).out, "checkpoint last"));
  expect_error(with(generate, {"--checkpoint", "best"}), 1, {"--checkpoint best", "no selected snapshot"});
  expect_error(with(generate, {"--checkpoint", "2"}), 1, {"--checkpoint 2", "has no snapshots"});
  exec_ok(with(generate, {"--checkpoint", "last"}));
}

TEST_CASE("selection: scoring snapshots does not change training, and a resumed run scores the same", "[reliability][selection]") {
  const fs::path dir = temp_dir("selection_resume");
  // The same run without snapshots: identical losses.
  exec_ok(train_args(dir / "plain", 4, 2));
  CHECK(loss_rows(dir / "plain") == loss_rows(selected_run()));
  // Interrupted after the first snapshot, resumed: the same rows, the same selection.
  exec_ok(with(train_args(dir / "resumed", 3, 3), {"--keep-every", "2"}));
  exec_ok(with(resume_args(dir / "resumed", 4, 2), {"--keep-every", "2"}));
  CHECK(loss_rows(dir / "resumed") == loss_rows(selected_run()));
  CHECK(slurp(dir / "resumed" / "validation.csv") == slurp(selected_run() / "validation.csv"));
  CHECK(slurp(dir / "resumed" / "discriminator.csv") == slurp(selected_run() / "discriminator.csv"));
  CHECK(fs::exists(dir / "resumed" / "best" / "checkpoint.bin"));  // its bytes differ: the first part ran with --iters 3
  // Resumed from before the last snapshot: its rows are replayed, not repeated.
  fs::copy_file(dir / "resumed" / "snapshots" / "00000002" / "checkpoint.bin", dir / "resumed" / "checkpoint.bin",
                fs::copy_options::overwrite_existing);
  exec_ok(with(resume_args(dir / "resumed", 4, 2), {"--keep-every", "2"}));
  CHECK(slurp(dir / "resumed" / "validation.csv") == slurp(selected_run() / "validation.csv"));
  CHECK(slurp(dir / "resumed" / "discriminator.csv") == slurp(selected_run() / "discriminator.csv"));
}

TEST_CASE("select: scoring a run's snapshots again gives its own rows and choice; --apply makes a choice the run's", "[reliability][selection]") {
  const fs::path dir = temp_dir("select");
  const fs::path run = dir / "run";
  fs::copy(selected_run(), run, fs::copy_options::recursive);
  const std::string rows = slurp(run / "validation.csv"), best = slurp(run / "best" / "checkpoint.bin");

  // The scorer reads nothing of training's state: the same binary scores every snapshot as
  // training did, byte for byte, and chooses the same one. Without --apply the run is untouched.
  const Result r = exec_ok({"select", "--model", run.string(), "--csv", (dir / "rows.csv").string()});
  CHECK(slurp(dir / "rows.csv") == rows);
  const std::string chosen = best == slurp(run / "snapshots" / "00000004" / "checkpoint.bin") ? "4" : "2";
  CHECK(contains(r.out, "chosen: snapshot " + chosen + " "));
  CHECK(contains(r.out, "snapshot 2: selection score"));
  CHECK(slurp(run / "validation.csv") == rows);
  CHECK(slurp(run / "best" / "checkpoint.bin") == best);
  CHECK_FALSE(fs::exists(run / "validation.csv.select"));
  CHECK_FALSE(fs::exists(run / "validation.csv.previous"));

  // --apply on a run whose selection was lost: the rows and RUNDIR/best come back, the old rows kept.
  fs::remove_all(run / "best");
  spit(run / "validation.csv", "iteration,selection,best\n2,1,1\n");
  exec_ok({"select", "--model", run.string(), "--apply"});
  CHECK(slurp(run / "validation.csv") == rows);
  CHECK(slurp(run / "validation.csv.previous") == "iteration,selection,best\n2,1,1\n");
  CHECK(slurp(run / "best" / "checkpoint.bin") == best);

  // Another scorer seed, more samples: the scorer's own noise, in rows of the same columns and
  // snapshots. Such rows are not training's, so --apply refuses them and the run stays as it was.
  const Result other = exec_ok({"select", "--model", run.string(), "--scorer-seed", "2", "--samples", "6", "--csv",
                                (dir / "other.csv").string()});
  CHECK(contains(other.out, "scorer: seed 2, 6 samples per reference"));
  const std::string other_rows = slurp(dir / "other.csv");
  CHECK(other_rows != rows);
  CHECK(lines_of(other_rows).size() == lines_of(rows).size());
  CHECK(lines_of(other_rows)[0] == lines_of(rows)[0]);
  CHECK(field(lines_of(other_rows)[1], 0) == field(lines_of(rows)[1], 0));
  expect_error({"select", "--model", run.string(), "--scorer-seed", "2", "--apply"}, 2, {"--apply", "the scorer training used"});
  expect_error({"select", "--model", run.string(), "--samples", "8", "--apply"}, 2, {"--apply", "the scorer training used"});
  expect_error({"select", "--model", run.string(), "--samples", "1"}, 2, {"--samples", "must be in [2, 1000]"});
  expect_error({"select", "--model", run.string(), "--scorer-seed", "-1"}, 2, {"--scorer-seed", ">= 0"});
  // The pace of the references' own continuations instead of the training tracks': the same
  // generations (KMD_40 equal), other speed ratios; not training's rows either.
  const Result own_pace = exec_ok({"select", "--model", run.string(), "--speed-against-train=false", "--csv",
                                   (dir / "own-pace.csv").string()});
  CHECK(contains(own_pace.out, "speed against the references' own pace (training's: seed 1, 16, the training tracks' pace)"));
  const std::vector<std::string> own_lines = lines_of(slurp(dir / "own-pace.csv")), lines = lines_of(rows);
  REQUIRE(own_lines.size() == lines.size());
  const std::size_t kmd = column_named(lines[0], "KMD_40"), speed = column_named(lines[0], "speed_ratio_40");
  for (std::size_t i = 1; i < lines.size(); ++i) {
    CHECK(field(own_lines[i], kmd) == field(lines[i], kmd));
    CHECK(field(own_lines[i], speed) != field(lines[i], speed));
  }
  expect_error({"select", "--model", run.string(), "--speed-against-train=false", "--apply"}, 2,
               {"--apply", "the scorer training used", "the training tracks' pace"});
  expect_error({"select", "--model", run.string(), "--speed-against-train=maybe"}, 2, {"--speed-against-train"});
  CHECK(slurp(run / "validation.csv") == rows);

  // The run's data moved: --data names it again, and it must be the same data.
  const fs::path data_copy = dir / "data", moved = dir / "data-moved", moved_run = dir / "moved-run";
  fs::copy(tiny_data(), data_copy, fs::copy_options::recursive);
  exec_ok(with(train_args(moved_run, 2, 2), {"--keep-every", "2", "--data", data_copy.string()}));
  fs::rename(data_copy, moved);
  expect_error({"select", "--model", moved_run.string()}, 1, {"no longer exists", "select: --data DIR"});
  CHECK(contains(exec_ok({"select", "--model", moved_run.string(), "--data", moved.string()}).out, "chosen: snapshot 2 "));
  expect_error({"select", "--model", moved_run.string(), "--data", (dir / "nowhere").string()}, 2, {"--data", "is not a folder"});
  std::vector<fs::path> tracks;
  for (const auto& e : fs::directory_iterator(moved / "train")) tracks.push_back(e.path());
  std::sort(tracks.begin(), tracks.end());
  REQUIRE(tracks.size() >= 2);
  fs::copy_file(tracks[0], tracks[1], fs::copy_options::overwrite_existing);
  expect_error({"select", "--model", moved_run.string(), "--data", moved.string()}, 2, {"--data", "is not the data", "fingerprint"});
  CHECK(slurp(run / "best" / "checkpoint.bin") == best);

  // Bad input: a clear one-line error, nothing written.
  expect_error({"select"}, 2, {"--model RUNDIR is required"});
  expect_error({"select", "--model", (dir / "missing").string()}, 2, {"--model", "is not a run directory"});
  expect_error({"select", "--model", run.string(), "--csv", (dir / "rows.csv").string()}, 2, {"--csv", "exists"});
  const fs::path plain = dir / "plain";
  exec_ok(train_args(plain, 2));
  expect_error({"select", "--model", plain.string()}, 1, {"has no snapshots", "--keep-every"});
  fs::create_directories(dir / "empty");
  expect_error({"select", "--model", (dir / "empty").string()}, 1, {"has no checkpoint.bin"});
  CHECK(fs::is_empty(dir / "empty"));
  CHECK_FALSE(fs::exists(plain / "validation.csv.select"));
}
