// libFuzzer target: the manifest reader. The input is CSV text; it goes through
//   1. data::parse_csv (records + the line each starts on), and
//   2. data::read_manifest(path, check_files = false) on the same bytes written to a file in
//      /dev/shm (tmpfs, so no disk traffic), which adds the header / field / number validation.
// Both must either succeed or throw std::runtime_error. A manifest that reads is written back
// with write_manifest and read again: the rows (file, identity, split, fps, width, height and
// every extra column) must survive the round trip.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "data/manifest.hpp"

namespace {

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_manifest: invariant violated: %s\n", what);
    std::abort();
  }
}

std::string scratch(const char* stem) {
  const char* dir = std::getenv("SUHMO_FUZZ_TMP");
  return std::string(dir ? dir : (access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp")) + "/suhmo_fuzz_" + stem + "_" +
         std::to_string(::getpid()) + ".csv";
}

void write_raw(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  check(f != nullptr, "cannot create the scratch file");
  check(std::fwrite(data, 1, size, f) == size, "cannot write the scratch file");
  std::fclose(f);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    std::vector<std::size_t> lines;
    const auto records = suhmo::data::parse_csv(text, "fuzz.csv", &lines);
    check(lines.size() == records.size(), "one start line per record");
    for (std::size_t i = 1; i < lines.size(); ++i) check(lines[i] > lines[i - 1], "start lines increase");
  } catch (const std::runtime_error&) {
  }

  static const std::string in_path = scratch("in"), out_path = scratch("out");
  write_raw(in_path, data, size);
  suhmo::data::Manifest m;
  try {
    m = suhmo::data::read_manifest(in_path, false);
  } catch (const std::runtime_error&) {
    return 0;
  }
  suhmo::data::write_manifest(out_path, m.rows);
  const suhmo::data::Manifest back = suhmo::data::read_manifest(out_path, false);  // must not throw
  check(back.rows.size() == m.rows.size(), "round trip: row count");
  for (std::size_t i = 0; i < m.rows.size(); ++i) {
    const auto &a = m.rows[i], &b = back.rows[i];
    check(a.file == b.file && a.identity == b.identity && a.split == b.split, "round trip: text columns");
    check(a.fps == b.fps && a.width == b.width && a.height == b.height, "round trip: numeric columns");
    for (const auto& [key, value] : a.extra) check(b.get(key) == value, "round trip: extra column");
  }
  return 0;
}
