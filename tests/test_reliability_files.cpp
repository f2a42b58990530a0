// What a command does with the paths it is given, through the CLI: an output path holding
// something other than a regular file is refused, a symlink is followed (never replaced), an
// output that is one of the inputs is refused, a bad second output costs nothing of the first,
// two writers of one path never mix, a signal leaves no temporary file, a run directory has one
// trainer at a time, and a request larger than memory or disk is refused before any work.
#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <sys/types.h>

#include <algorithm>

#include "data/npy.hpp"
#include "test_reliability_util.hpp"

using namespace suhmo;
using namespace reliability;

namespace {

std::vector<std::string> generate_args(const std::string& ref, const std::string& out, int frames = 20, int samples = 2) {
  return {"generate", "--model", tiny_model().string(), "--reference", ref, "--out", out, "--frames", std::to_string(frames),
          "--samples", std::to_string(samples), "--threads", "1"};
}

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

/// Names in `dir` (recursively) that look like a temporary file of io::AtomicFile.
std::vector<std::string> temp_files(const fs::path& dir) {
  std::vector<std::string> found;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (contains(e.path().filename().string(), ".tmp")) found.push_back(e.path().string());
  return found;
}

bool still_a_fifo(const fs::path& p) {
  struct stat st{};
  return ::lstat(p.c_str(), &st) == 0 && S_ISFIFO(st.st_mode);
}

}  // namespace

TEST_CASE("outputs: a FIFO, a folder or a link to a FIFO at the path is refused and left as it was", "[reliability][files]") {
  const fs::path dir = temp_dir("out_special");
  const std::string ref = pose_npy(dir);
  const fs::path fifo = dir / "pipe.npy", folder = dir / "folder.npy", link = dir / "link.npy";
  REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
  fs::create_directory(folder);
  fs::create_symlink(fifo, link);
  for (const fs::path& out : {fifo, folder, link}) {
    INFO(out);
    const Result r = exec_suhmo(generate_args(ref, out.string()));
    CHECK(r.code == 1);
    CHECK(contains(r.err, "--out " + out.string()));
    CHECK(contains(r.err, "not a regular file"));
  }
  CHECK(still_a_fifo(fifo));
  CHECK(fs::is_directory(folder));
  CHECK(fs::is_symlink(link));
  // eval --json and render --out go through the same checks.
  const Result e = exec_suhmo({"eval", "--generated", ref, "--data", tiny_data(), "--json", link.string()});
  CHECK(e.code == 1);
  CHECK(contains(e.err, "--json " + link.string()));
  CHECK(fs::is_symlink(link));
  CHECK(still_a_fifo(fifo));
  const fs::path png_fifo = dir / "pipe.png";
  REQUIRE(::mkfifo(png_fifo.c_str(), 0644) == 0);
  const Result r = exec_suhmo({"render", "--input", ref, "--out", png_fifo.string()});
  CHECK(r.code == 1);
  CHECK(contains(r.err, "--out " + png_fifo.string()));
  CHECK(still_a_fifo(png_fifo));
  CHECK(temp_files(dir).empty());
}

TEST_CASE("outputs: a symlink to a regular file is followed; the link stays and its file gets the output", "[reliability][files]") {
  const fs::path dir = temp_dir("out_symlink");
  const std::string ref = pose_npy(dir);
  const fs::path real = dir / "real.npy", link = dir / "link.npy";
  data::write_npy(real.string(), {68, 2}, std::vector<float>(136, 1.0f).data());
  fs::create_symlink(real, link);
  exec_ok(generate_args(ref, link.string(), 5, 2));
  CHECK(fs::is_symlink(link));
  CHECK(data::read_npy(real.string()).shape == std::vector<std::size_t>{2, 6, 68, 2});
  // A dangling link is refused rather than replaced by a file.
  const fs::path dangling = dir / "dangling.npy";
  fs::create_symlink(dir / "nowhere" / "x.npy", dangling);
  const Result r = exec_suhmo(generate_args(ref, dangling.string()));
  CHECK(r.code == 1);
  CHECK(contains(r.err, dangling.string()));
  CHECK(fs::is_symlink(dangling));
  CHECK(temp_files(dir).empty());
}

TEST_CASE("outputs: --out equal to an input (by name, link or hard link) is refused, the input unchanged", "[reliability][files]") {
  const fs::path dir = temp_dir("out_is_input");
  const std::string ref = pose_npy(dir);
  const std::string before = slurp(ref);
  const fs::path hard = dir / "hard.npy", soft = dir / "soft.npy";
  fs::create_hard_link(ref, hard);
  fs::create_symlink(ref, soft);
  for (const std::string& out : {ref, hard.string(), soft.string()}) {
    INFO(out);
    const Result r = exec_suhmo(generate_args(ref, out));
    CHECK(r.code == 1);
    CHECK(contains(r.err, "same file as --reference"));
    CHECK(slurp(ref) == before);
  }
  const Result r = exec_suhmo({"render", "--input", ref, "--out", ref});
  CHECK(r.code != 0);
  CHECK(slurp(ref) == before);
}

TEST_CASE("outputs: a bad --gif is found before --out is touched (all outputs or none)", "[reliability][files]") {
  const fs::path dir = temp_dir("out_all_or_none");
  const std::string ref = pose_npy(dir), keep = (dir / "keep.npy").string();
  exec_ok(generate_args(ref, keep, 5, 2));
  const std::string before = slurp(keep);
  std::vector<std::string> args = generate_args(ref, keep, 9, 3);
  args.insert(args.end(), {"--gif", "/nonexistent/x.gif"});
  const Result r = exec_suhmo(args);
  CHECK(r.code != 0);
  CHECK(contains(r.err, "--gif"));
  CHECK(slurp(keep) == before);
  CHECK(temp_files(dir).empty());
}

TEST_CASE("outputs: two generate runs onto one path both succeed and leave one whole array", "[reliability][files]") {
  const fs::path dir = temp_dir("out_concurrent");
  const std::string ref = pose_npy(dir), out = (dir / "same.npy").string();
  for (int round = 0; round < 4; ++round) {
    Child a(generate_args(ref, out, 300, 3)), b(generate_args(ref, out, 200, 5));
    const Result ra = a.wait(), rb = b.wait();
    CHECK(ra.code == 0);
    CHECK(rb.code == 0);
    const auto shape = data::read_npy(out).shape;
    CHECK((shape == std::vector<std::size_t>{3, 301, 68, 2} || shape == std::vector<std::size_t>{5, 201, 68, 2}));
  }
  CHECK(temp_files(dir).empty());
}

TEST_CASE("signals: SIGINT, SIGTERM or SIGHUP during a long write leave no temporary file", "[reliability][files]") {
  const fs::path dir = temp_dir("out_signal");
  const std::string ref = pose_npy(dir), out = (dir / "big.npy").string();
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    DYNAMIC_SECTION("signal " << sig) {
      Child c(generate_args(ref, out, 200000, 2));
      // Wait until the output's temporary file exists: the signal then lands mid-write.
      while (c.running() && temp_files(dir).empty() && c.seconds() < 30) std::this_thread::sleep_for(std::chrono::milliseconds(5));
      REQUIRE(c.running());
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      c.send(sig);
      const Result r = c.wait();
      CHECK(r.signal == sig);
      CHECK(temp_files(dir).empty());
      CHECK_FALSE(fs::exists(out));
    }
  }
}

TEST_CASE("memory: generate and train refuse what cannot fit, with the bytes needed and available, before any output",
          "[reliability][files]") {
  const fs::path dir = temp_dir("memory_bound");
  const std::string ref = pose_npy(dir), out = (dir / "huge.npy").string();
  // The array is streamed to disk, so a result larger than memory but not than the disk is fine,
  // and one larger than the disk is refused by its size.
  Result r = exec_suhmo(generate_args(ref, out, 1000000, 4096));
  CHECK(r.code == 1);
  CHECK(contains(r.err, "--out " + out + " would be 2.23 TB (" + std::to_string(4096ULL * 1000001 * 136 * 4 + 128) + " bytes)"));
  CHECK(contains(r.err, "free on its file system"));
  CHECK_FALSE(fs::exists(out));

  // Under an address-space limit (ulimit -v 2 GB) the refusal names it, instead of std::bad_alloc.
  const std::string limited = "ulimit -v 2000000 && exec " + std::string(SUHMO_BINARY) + " ";
  const auto shell = [&](const std::string& args) {
    const std::string err = (dir / "err").string();
    const int status = std::system((limited + args + " 2> " + err + " > /dev/null").c_str());
    return std::make_pair(WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(err));
  };
  auto [code, err] = shell("generate --model " + tiny_model().string() + " --reference " + ref + " --out " + out +
                           " --frames 100000 --samples 4096 --video " + (dir / "x.mp4").string() + " --threads 1");
  INFO(err);
  CHECK(code == 1);
  CHECK(contains(err, "needs about"));
  CHECK(contains(err, "ulimit -v"));
  CHECK_FALSE(contains(err, "bad_alloc"));
  CHECK_FALSE(fs::exists(out));

  const fs::path run = dir / "run";
  std::tie(code, err) = shell("train --data " + tiny_data() + " --out " + run.string() + " --batch 4096 --hidden 2048 --iters 1 --threads 1");
  INFO(err);
  CHECK(code == 1);
  CHECK(contains(err, "a training step of --batch 4096"));
  CHECK(contains(err, "needs about"));
  CHECK_FALSE(contains(err, "bad_alloc"));
  CHECK_FALSE(fs::exists(run / "checkpoint.bin"));
}

TEST_CASE("lock: a second trainer on a run directory is refused with the holder's pid", "[reliability][files]") {
  const fs::path run = temp_dir("lock") / "run";
  exec_ok(train_args(run, 1));
  Child first(resume_args(run, 100000, 50));
  // The first trainer holds the lock once its log grows.
  const std::size_t rows = csv_rows(run);
  while (first.running() && csv_rows(run) == rows && first.seconds() < 60) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  REQUIRE(first.running());
  for (const std::vector<std::string>& args : {resume_args(run, 100001), train_args(run, 5)}) {
    const Result r = exec_suhmo(args);
    CHECK(r.code == 1);
    CHECK(contains(r.err, run.string() + " is in use by another process (pid " + std::to_string(first.pid()) + ","));
  }
  first.send(SIGTERM);
  CHECK(first.wait().code == 128 + SIGTERM);
  // Once the holder has gone, the run can be continued.
  exec_ok(resume_args(run, 3));
}
