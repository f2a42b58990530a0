// Crash-safe file output: a file is either absent, its old version, or complete.
//
// Outputs (datasets, manifests) are written to `path + ".tmp"`, flushed to disk with fsync and
// renamed over `path`; rename is atomic on POSIX, so a reader or a crash never sees half a file.
#pragma once

#include <string>
#include <string_view>

namespace suhmo::data {

/// Writes `bytes` to `path` atomically. Throws std::runtime_error naming the path on any failure
/// (e.g. disk full), leaving no temporary file behind.
void write_file_atomic(const std::string& path, std::string_view bytes);

}  // namespace suhmo::data
