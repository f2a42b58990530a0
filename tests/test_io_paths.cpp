// io::output_target / require_output / require_input_file / same_file, io::DirectoryLock and
// io::available_memory / require_memory: the primitives behind the CLI's path and size checks.
#include <catch2/catch.hpp>

#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "io/dir_lock.hpp"
#include "io/memory.hpp"
#include "io/paths.hpp"
#include "tests/temp_dir.hpp"

using Catch::Matchers::Contains;
using suhmo::test::temp_dir;
namespace fs = std::filesystem;
namespace io = suhmo::io;

TEST_CASE("output_target: new names and regular files as they are, symlinks resolved, anything else refused", "[io]") {
  const fs::path dir = temp_dir("io_paths");
  const std::string file = (dir / "a.npy").string();
  std::ofstream(file) << "x";
  CHECK(io::output_target((dir / "new.npy").string(), "--out") == (dir / "new.npy").string());
  CHECK(io::output_target(file, "--out") == file);
  fs::create_symlink(file, dir / "link.npy");
  CHECK(fs::equivalent(io::output_target((dir / "link.npy").string(), "--out"), file));
  CHECK_THROWS_WITH(io::output_target(dir.string(), "--out " + dir.string()), Contains("--out " + dir.string()) && Contains("a folder"));
  CHECK_THROWS_WITH(io::output_target("/dev/null", "--json /dev/null"), Contains("a character device"));
  fs::create_symlink("/dev/null", dir / "null.json");
  CHECK_THROWS_WITH(io::output_target((dir / "null.json").string(), "--json"), Contains("symbolic link to a character device"));
  fs::create_symlink(dir / "missing" / "x", dir / "dangling");
  CHECK_THROWS_WITH(io::output_target((dir / "dangling").string(), "--out"), Contains("leads nowhere"));
  REQUIRE(::mkfifo((dir / "fifo").c_str(), 0644) == 0);
  CHECK_THROWS_WITH(io::output_target((dir / "fifo").string(), "--out"), Contains("a FIFO"));
  CHECK_THROWS_WITH(io::require_output((dir / "missing" / "x.npy").string(), "--out"), Contains("does not exist"));
}

TEST_CASE("require_input_file and same_file", "[io]") {
  const fs::path dir = temp_dir("io_inputs");
  const std::string file = (dir / "a.npy").string();
  std::ofstream(file) << "x";
  CHECK_NOTHROW(io::require_input_file(file, "--reference"));
  CHECK_THROWS_WITH(io::require_input_file(dir.string(), "--reference"), Contains("--reference " + dir.string() + " is a folder"));
  CHECK_THROWS_WITH(io::require_input_file((dir / "none").string(), "--reference"), Contains("no such file"));
  REQUIRE(::mkfifo((dir / "fifo").c_str(), 0644) == 0);
  CHECK_THROWS_WITH(io::require_input_file((dir / "fifo").string(), "--reference"), Contains("a FIFO"));
  fs::create_hard_link(file, dir / "hard.npy");
  CHECK(io::same_file(file, (dir / "hard.npy").string()));
  CHECK(io::same_file(file, (dir / "." / "a.npy").string()));
  CHECK_FALSE(io::same_file(file, (dir / "none").string()));
  CHECK_THROWS_WITH(io::require_distinct((dir / "hard.npy").string(), "--out", file, "--reference"), Contains("same file as --reference"));
}

TEST_CASE("DirectoryLock: one holder at a time, the next is told the holder's pid; released with the holder", "[io]") {
  const fs::path dir = temp_dir("io_lock");
  int ready[2];
  REQUIRE(::pipe(ready) == 0);
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    io::DirectoryLock held(dir.string());
    const char byte = 1;
    if (::write(ready[1], &byte, 1) != 1) ::_exit(1);
    ::pause();  // until killed
    ::_exit(0);
  }
  char byte = 0;
  REQUIRE(::read(ready[0], &byte, 1) == 1);
  CHECK_THROWS_WITH(io::DirectoryLock(dir.string()), Contains(dir.string() + " is in use by another process (pid " + std::to_string(child) + ","));
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  CHECK_NOTHROW(io::DirectoryLock(dir.string()));
  ::close(ready[0]);
  ::close(ready[1]);
}

TEST_CASE("available_memory follows MemAvailable and the address-space limit; require_memory names both numbers", "[io]") {
  const io::MemoryAvailable m = io::available_memory();
  CHECK(m.bytes > 0);
  CHECK_NOTHROW(io::require_memory(1000, "a tiny request"));
  CHECK_THROWS_WITH(io::require_memory(std::uint64_t{1} << 62, "generate --samples 4096"),
                    Contains("generate --samples 4096 needs about 4.61 EB (4611686018427387904 bytes)") && Contains("available ("));
  CHECK(io::format_bytes(2228228000000) == "2.23 TB");
  CHECK(io::format_bytes(512) == "512 bytes");
  // Under ulimit -v the limit is what counts (checked in a child: the limit cannot be raised again).
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    std::ifstream statm("/proc/self/statm");
    std::uint64_t pages = 0;
    statm >> pages;
    const std::uint64_t room = std::uint64_t{64} << 20, limit = pages * static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE)) + room;
    rlimit r{limit, limit};
    ::setrlimit(RLIMIT_AS, &r);
    const io::MemoryAvailable limited = io::available_memory();
    ::_exit(limited.bytes <= room && limited.source.find("ulimit -v") != std::string::npos ? 0 : 1);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  CHECK((WIFEXITED(status) && WEXITSTATUS(status) == 0));
}
