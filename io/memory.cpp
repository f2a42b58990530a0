#include "io/memory.hpp"

#include <sys/resource.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace suhmo::io {

namespace {

constexpr std::uint64_t kUnknown = std::numeric_limits<std::uint64_t>::max();

std::uint64_t meminfo_available() {
  std::ifstream in("/proc/meminfo");
  std::string key, unit;
  std::uint64_t kb = 0;
  while (in >> key >> kb) {
    std::getline(in, unit);
    if (key == "MemAvailable:") return kb * 1024;
  }
  return kUnknown;
}

// Bytes mapped by this process now (VmSize), the quantity RLIMIT_AS bounds.
std::uint64_t mapped_now() {
  std::ifstream in("/proc/self/statm");
  std::uint64_t pages = 0;
  if (!(in >> pages)) return 0;
  return pages * static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
}

}  // namespace

MemoryAvailable available_memory() {
  MemoryAvailable m{meminfo_available(), "MemAvailable in /proc/meminfo"};
  if (m.bytes == kUnknown) m.source = "unknown";
  rlimit r{};
  if (::getrlimit(RLIMIT_AS, &r) == 0 && r.rlim_cur != RLIM_INFINITY) {
    const std::uint64_t limit = r.rlim_cur, used = mapped_now();
    const std::uint64_t room = limit > used ? limit - used : 0;
    if (room < m.bytes) m = {room, "the address-space limit (ulimit -v " + std::to_string(limit / 1024) + ") less what is mapped now"};
  }
  return m;
}

std::uint64_t available_disk(const std::string& dir) {
  struct statvfs s{};
  if (::statvfs(dir.c_str(), &s) != 0) return kUnknown;
  return static_cast<std::uint64_t>(s.f_bavail) * s.f_frsize;
}

std::string format_bytes(std::uint64_t bytes) {
  static const char* units[] = {"bytes", "KB", "MB", "GB", "TB", "PB", "EB"};
  double v = static_cast<double>(bytes);
  int u = 0;
  while (v >= 1000 && u < 6) v /= 1000, ++u;
  char buf[32];
  if (u == 0)
    std::snprintf(buf, sizeof buf, "%llu bytes", static_cast<unsigned long long>(bytes));
  else
    std::snprintf(buf, sizeof buf, "%.2f %s", v, units[u]);
  return buf;
}

void require_memory(std::uint64_t needed, const std::string& what) {
  const MemoryAvailable m = available_memory();
  if (needed <= m.bytes) return;
  throw std::runtime_error(what + " needs about " + format_bytes(needed) + " (" + std::to_string(needed) +
                           " bytes) of memory, more than the " + format_bytes(m.bytes) + " (" + std::to_string(m.bytes) +
                           " bytes) available (" + m.source + ")");
}

}  // namespace suhmo::io
