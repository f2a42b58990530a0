// The files a command names on its command line, checked together before any work: every
// output can be written where it is asked for (io::require_output: a new name or a regular
// file, symlinks followed, a writable folder), no output is one of the inputs or another
// output, and every input file is a regular file. A failing check names the flag and the path.
#pragma once

#include <string>
#include <vector>

namespace suhmo::cli {

struct FlagPath {
  std::string flag;  ///< "--out"
  std::string path;  ///< "" = not given, skipped
};

/// Throws std::runtime_error at the first problem (exit 1).
void require_files(const std::vector<FlagPath>& outputs, const std::vector<FlagPath>& input_files);

}  // namespace suhmo::cli
