// io::AtomicFile / io::write_file_atomic: one test per failure path, plus concurrent writers.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <stdexcept>
#include <string>
#include <thread>

#include "io/atomic_file.hpp"
#include "tests/temp_dir.hpp"

using suhmo::io::AtomicFile;
using suhmo::io::write_file_atomic;
using suhmo::test::temp_dir;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Names in `dir` that look like one of AtomicFile's temporary files.
std::vector<std::string> temp_debris(const fs::path& dir) {
  std::vector<std::string> found;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp") != std::string::npos) found.push_back(e.path().string());
  return found;
}

/// Runs `body` in a child process and returns its exit code; for limits and identities that
/// must not leak into the test process.
int in_child(const std::function<int()>& body) {
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) ::_exit(body());
  int status = 0;
  ::waitpid(pid, &status, 0);
  REQUIRE(WIFEXITED(status));
  return WEXITSTATUS(status);
}

/// 0 when `write` throws a message naming `path` and containing `reason`, 1 when it does not
/// throw, 2 when the message lacks either.
int expect_failure(const std::function<void()>& write, const std::string& path, const std::string& reason) {
  try {
    write();
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    return msg.find(path) != std::string::npos && msg.find(reason) != std::string::npos ? 0 : 2;
  }
  return 1;
}

}  // namespace

TEST_CASE("write_file_atomic writes, replaces and leaves no temporary file", "[io]") {
  const fs::path dir = temp_dir("io_ok");
  const std::string path = (dir / "out.bin").string();
  write_file_atomic(path, "first");
  CHECK(slurp(path) == "first");
  write_file_atomic(path, std::string("second\0binary", 13));
  CHECK(slurp(path) == std::string("second\0binary", 13));
  write_file_atomic(path, "");
  CHECK(fs::file_size(path) == 0);
  CHECK(temp_debris(dir).empty());
}

TEST_CASE("AtomicFile: the temporary file is unique and lives next to the target", "[io]") {
  const fs::path dir = temp_dir("io_names");
  const std::string path = (dir / "out.npy").string();
  AtomicFile a(path), b(path);
  CHECK(a.temp_path() != b.temp_path());
  CHECK(fs::path(a.temp_path()).parent_path() == dir);
  CHECK(a.temp_path().rfind(path + ".tmp-", 0) == 0);
  CHECK(fs::exists(a.temp_path()));
  CHECK_FALSE(a.committed());
}

TEST_CASE("AtomicFile: an exception before commit leaves neither the target nor debris", "[io]") {
  const fs::path dir = temp_dir("io_throw");
  const std::string path = (dir / "out.gif").string();
  write_file_atomic(path, "old");
  CHECK_THROWS_AS(([&] {
                    AtomicFile f(path);
                    f.write("half of the new ");
                    throw std::runtime_error("the encoder failed");
                  }()),
                  std::runtime_error);
  CHECK(slurp(path) == "old");
  CHECK(temp_debris(dir).empty());
}

TEST_CASE("write_file_atomic: a missing folder is an error naming the file", "[io]") {
  const fs::path dir = temp_dir("io_missing");
  const std::string path = (dir / "no" / "such" / "out.csv").string();
  CHECK_THROWS_WITH(write_file_atomic(path, "x"), Contains(path) && Contains(std::strerror(ENOENT)));
  CHECK_FALSE(fs::exists(dir / "no"));
}

TEST_CASE("write_file_atomic: an unwritable folder is an error, the old file stays", "[io]") {
  const fs::path dir = temp_dir("io_readonly");
  const fs::path folder = dir / "locked";
  fs::create_directories(folder);
  const std::string path = (folder / "out.json").string();
  write_file_atomic(path, "old");
  ::chmod(folder.c_str(), 0555);
  // Root ignores permissions, so the write is tried as an unprivileged user in a child.
  const int code = in_child([&] {
    if (::geteuid() == 0 && ::setuid(65534) != 0) return 3;
    return expect_failure([&] { write_file_atomic(path, "new"); }, path, std::strerror(EACCES));
  });
  ::chmod(folder.c_str(), 0755);
  CHECK(code == 0);  // 1: the write succeeded; 2: the message lacks the path or the reason
  CHECK(slurp(path) == "old");
  CHECK(temp_debris(dir).empty());
}

TEST_CASE("write_file_atomic: a failed write (full disk) keeps the old file and removes the temporary", "[io]") {
  const fs::path dir = temp_dir("io_full");
  const std::string path = (dir / "big.npy").string();
  write_file_atomic(path, "old");
  // With RLIMIT_FSIZE at 64 bytes and SIGXFSZ ignored, write() fails with EFBIG, as it would
  // with ENOSPC on a full disk.
  const int code = in_child([&] {
    ::signal(SIGXFSZ, SIG_IGN);
    rlimit lim{64, 64};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    return expect_failure([&] { write_file_atomic(path, std::string(4096, 'x')); }, path, std::strerror(EFBIG));
  });
  CHECK(code == 0);
  CHECK(slurp(path) == "old");
  CHECK(temp_debris(dir).empty());
}

TEST_CASE("write_file_atomic: a folder at the path is refused before anything is written", "[io]") {
  const fs::path dir = temp_dir("io_onto_dir");
  const fs::path target = dir / "a_folder";
  fs::create_directories(target / "child");
  CHECK_THROWS_WITH(write_file_atomic(target.string(), "x"), Contains(target.string()) && Contains("a folder"));
  CHECK(fs::is_directory(target / "child"));
  CHECK(temp_debris(dir).empty());
}

TEST_CASE("write_file_atomic: concurrent writers of one path both succeed, the result is one whole file", "[io]") {
  const fs::path dir = temp_dir("io_concurrent");
  const std::string path = (dir / "shared.npy").string();
  const std::string a(1 << 20, 'a'), b(1 << 20, 'b');
  for (int round = 0; round < 10; ++round) {
    bool ok_a = false, ok_b = false;
    const auto writer = [&](const std::string& bytes, bool& ok) {
      return std::thread([&path, &bytes, &ok] {
        try {
          write_file_atomic(path, bytes);
          ok = true;
        } catch (const std::exception&) {
        }
      });
    };
    std::thread ta = writer(a, ok_a), tb = writer(b, ok_b);
    ta.join();
    tb.join();
    CHECK(ok_a);
    CHECK(ok_b);
    const std::string result = slurp(path);
    CHECK((result == a || result == b));
  }
  CHECK(temp_debris(dir).empty());
}
