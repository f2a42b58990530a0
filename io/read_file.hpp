// The whole content of a file, as bytes.
#pragma once

#include <string>

namespace suhmo::io {

/// Throws std::runtime_error naming `path` when it cannot be opened or read.
std::string read_file(const std::string& path);

}  // namespace suhmo::io
