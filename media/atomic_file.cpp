// AtomicFile: temp name in the destination folder (rename is only atomic within a filesystem).
#include "media/atomic_file.hpp"

#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace suhmo::media {

namespace {
std::string make_temp_name(const std::string& final_path) {
  static std::atomic<unsigned> counter{0};
  return final_path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}
}  // namespace

AtomicFile::AtomicFile(std::string final_path) : final_(std::move(final_path)), temp_(make_temp_name(final_)) {}

AtomicFile::~AtomicFile() {
  if (!committed_) std::remove(temp_.c_str());
}

void AtomicFile::commit() {
  if (std::rename(temp_.c_str(), final_.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(temp_.c_str());
    throw std::runtime_error("cannot move " + temp_ + " to " + final_ + ": " + why);
  }
  committed_ = true;
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace suhmo::media
