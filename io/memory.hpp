// How much memory a process can still take, for refusing a request that cannot fit before any
// work is done (instead of a std::bad_alloc, or the OOM killer, hours later).
#pragma once

#include <cstdint>
#include <string>

namespace suhmo::io {

struct MemoryAvailable {
  std::uint64_t bytes = 0;  ///< the smaller of the two limits below
  std::string source;       ///< which limit that is, for messages
};

/// MemAvailable of /proc/meminfo, or the room left under the address-space limit (ulimit -v,
/// RLIMIT_AS, minus what the process maps now) when that is smaller. Without /proc/meminfo
/// (not Linux) and without a limit: UINT64_MAX, "unknown".
MemoryAvailable available_memory();

/// Free bytes for an unprivileged writer on the file system holding `dir`; UINT64_MAX if unknown.
std::uint64_t available_disk(const std::string& dir);

/// "2.20 TB" / "512.0 MB" / "12 KB": a byte count for people (powers of 1000).
std::string format_bytes(std::uint64_t bytes);

/// Throws std::runtime_error "WHAT needs N (B bytes), more than the M (B bytes) available
/// (SOURCE)" when `needed` exceeds available_memory().
void require_memory(std::uint64_t needed, const std::string& what);

}  // namespace suhmo::io
