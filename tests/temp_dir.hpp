// The test suite's one temporary-folder helper.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace suhmo::test {

/// A fresh, empty folder under the system temp dir, unique to this process, this call and
/// `name` (which only makes it recognisable). Every folder made here is removed when the test
/// process exits.
inline std::filesystem::path temp_dir(const std::string& name) {
  struct Made {
    std::vector<std::filesystem::path> dirs;
    ~Made() {
      std::error_code ec;
      for (const auto& d : dirs) std::filesystem::remove_all(d, ec);
    }
  };
  static Made made;
  static int calls = 0;
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("suhmo_test_" + std::to_string(::getpid()) + "_" + std::to_string(calls++) + "_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  made.dirs.push_back(dir);
  return dir;
}

}  // namespace suhmo::test
