// Helpers for the [reliability] tests: run the suhmo binary (SUHMO_BINARY) as a child process with
// its output captured, optionally under a file-size limit (a "full disk"), signal it at chosen
// moments, and build the tiny dataset / run directories the fault tests share.
#pragma once

#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "data/npy.hpp"
#include "tests/temp_dir.hpp"

namespace reliability {

namespace fs = std::filesystem;

using suhmo::test::temp_dir;

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

inline void spit(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

struct Result {
  int code = -1;    ///< exit code, or -1 when killed by a signal
  int signal = 0;   ///< the signal that killed it, or 0
  std::string out, err;
};

struct Options {
  double timeout = 60;         ///< seconds before the child is killed and the test fails
  long long fsize_limit = -1;  ///< RLIMIT_FSIZE in bytes (with SIGXFSZ ignored), -1 = none
};

/// A running `suhmo ARGS...` with stdout/stderr going to files in a private folder.
class Child {
 public:
  explicit Child(const std::vector<std::string>& args, const Options& o = {}) : opts_(o) {
    static int counter = 0;
    io_ = temp_dir("io_" + std::to_string(counter++));
    const std::string out = (io_ / "out").string(), err = (io_ / "err").string();
    std::vector<std::string> argv{SUHMO_BINARY};
    argv.insert(argv.end(), args.begin(), args.end());
    start_ = std::chrono::steady_clock::now();
    pid_ = ::fork();
    REQUIRE(pid_ >= 0);
    if (pid_ == 0) {
      const int fo = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int fe = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fo, 1);
      ::dup2(fe, 2);
      if (o.fsize_limit >= 0) {
        ::signal(SIGXFSZ, SIG_IGN);  // stays ignored across exec: writes fail with EFBIG instead
        rlimit r{static_cast<rlim_t>(o.fsize_limit), static_cast<rlim_t>(o.fsize_limit)};
        ::setrlimit(RLIMIT_FSIZE, &r);
      }
      std::vector<char*> cargs;
      for (std::string& a : argv) cargs.push_back(a.data());
      cargs.push_back(nullptr);
      ::execv(cargs[0], cargs.data());
      ::_exit(127);
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() {
    if (!done_) {
      ::kill(pid_, SIGKILL);
      int st;
      ::waitpid(pid_, &st, 0);
    }
    std::error_code ec;
    fs::remove_all(io_, ec);
  }

  pid_t pid() const { return pid_; }
  double seconds() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }
  void send(int sig) { ::kill(pid_, sig); }

  /// True while the child runs; collects its status when it has ended.
  bool running() {
    if (done_) return false;
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) finish(st);
    return !done_;
  }

  Result wait() {
    while (running()) {
      if (seconds() > opts_.timeout) {
        send(SIGKILL);
        int st;
        ::waitpid(pid_, &st, 0);
        finish(st);
        FAIL("suhmo did not finish within " << opts_.timeout << " s; stderr:\n" << slurp(io_ / "err"));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    // Under scripts/sanitize.sh the child is instrumented too: a report there is a failure here.
    INFO("stderr: " << result_.err);
    CHECK(result_.err.find("Sanitizer") == std::string::npos);
    CHECK(result_.err.find("runtime error:") == std::string::npos);
    CHECK(result_.code != 86);
    return result_;
  }

 private:
  void finish(int st) {
    done_ = true;
    result_.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    result_.signal = WIFSIGNALED(st) ? WTERMSIG(st) : 0;
    result_.out = slurp(io_ / "out");
    result_.err = slurp(io_ / "err");
  }

  Options opts_;
  fs::path io_;
  pid_t pid_ = -1;
  bool done_ = false;
  Result result_;
  std::chrono::steady_clock::time_point start_;
};

inline Result exec_suhmo(const std::vector<std::string>& args, const Options& o = {}) {
  Child c(args, o);
  return c.wait();
}

/// exec_suhmo that requires exit code 0 (and shows stderr otherwise).
inline Result exec_ok(const std::vector<std::string>& args, const Options& o = {}) {
  Result r = exec_suhmo(args, o);
  INFO("stderr: " << r.err);
  REQUIRE(r.code == 0);
  return r;
}

/// `suhmo synth --clips 4 --frames 120`, made once per test process.
inline const std::string& tiny_data() {
  static const std::string dir = [] {
    const fs::path d = temp_dir("data") / "synth";
    const Result r = exec_suhmo({"synth", "--out", d.string(), "--clips", "4", "--frames", "120", "--seed", "5"});
    REQUIRE(r.code == 0);
    return d.string();
  }();
  return dir;
}

/// The flags of a tiny, quick, deterministic training run.
inline std::vector<std::string> train_args(const fs::path& run, long long iters, long long every = 1) {
  return {"train", "--data", tiny_data(), "--out", run.string(), "--hidden", "16", "--batch", "4",
          "--pred-len", "8", "--iters", std::to_string(iters), "--threads", "1", "--seed", "3",
          "--checkpoint-every", std::to_string(every), "--quiet"};
}

/// A one-iteration run on tiny_data(), trained once per test binary (the model the output tests use).
inline const fs::path& tiny_model() {
  static const fs::path run = [] {
    const fs::path r = temp_dir("tiny_model") / "run";
    exec_ok(train_args(r, 1));
    return r;
  }();
  return run;
}

/// A reference pose (68 points) written as .npy into `dir`.
inline std::string pose_npy(const fs::path& dir) {
  const std::string path = (dir / "pose.npy").string();
  std::vector<float> pose(136);
  for (int i = 0; i < 136; ++i) pose[i] = 100.0f + static_cast<float>((i * 37) % 50);
  suhmo::data::write_npy(path, {68, 2}, pose.data());
  return path;
}

inline std::vector<std::string> resume_args(const fs::path& run, long long iters, long long every = 1) {
  return {"train", "--resume", "--data", tiny_data(), "--out", run.string(), "--iters", std::to_string(iters),
          "--threads", "1", "--checkpoint-every", std::to_string(every), "--quiet"};
}

/// `args` with `extra` applied: a "--flag value" pair whose flag is already in `args` replaces
/// its value (the CLI refuses a repeated flag); anything else is appended.
inline std::vector<std::string> with_flags(std::vector<std::string> args, const std::vector<std::string>& extra) {
  for (std::size_t i = 0; i < extra.size(); ++i) {
    const bool pair = extra[i].rfind("--", 0) == 0 && i + 1 < extra.size() && extra[i + 1].rfind("--", 0) != 0;
    const auto it = std::find(args.begin(), args.end(), extra[i]);
    if (pair && it != args.end() && it + 1 != args.end()) {
      *(it + 1) = extra[++i];
      continue;
    }
    args.push_back(extra[i]);
    if (pair) args.push_back(extra[++i]);
  }
  return args;
}

/// Lines of losses.csv with the last (`seconds`) column cut off.
inline std::vector<std::string> loss_rows(const fs::path& run) {
  std::vector<std::string> rows;
  std::istringstream in(slurp(run / "losses.csv"));
  for (std::string line; std::getline(in, line);) rows.push_back(line.substr(0, line.rfind(',')));
  return rows;
}

/// Number of complete data rows (after the header) in losses.csv.
inline std::size_t csv_rows(const fs::path& run) {
  const std::string s = slurp(run / "losses.csv");
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n > 0 ? n - 1 : 0;
}

}  // namespace reliability
