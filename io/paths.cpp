// The path checks with lstat/stat/access: std::filesystem has no inode comparison that does not
// throw on a missing file, and no way to say what kind of special file is in the way.
#include "io/paths.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace suhmo::io {

namespace {

std::string kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "not a regular file";
}

std::string folder_of(const std::string& path) {
  const std::string dir = std::filesystem::path(path).parent_path().string();
  return dir.empty() ? "." : dir;
}

}  // namespace

std::string describe_file_type(const std::string& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) return std::strerror(errno);
  return S_ISREG(st.st_mode) ? "a regular file" : kind(st.st_mode);
}

std::string output_target(const std::string& path, const std::string& what) {
  struct stat st{};
  if (path.empty()) throw std::runtime_error(what + ": empty path");
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return path;  // a new file
    throw std::runtime_error(what + ": " + std::strerror(errno));
  }
  if (S_ISREG(st.st_mode)) return path;
  if (!S_ISLNK(st.st_mode)) throw std::runtime_error(what + " is " + kind(st.st_mode) + ", not a regular file; refusing to replace it");
  // A symlink: the write goes to the file it names, so the link (and what else uses it) stays.
  char resolved[PATH_MAX];
  if (::realpath(path.c_str(), resolved) == nullptr)
    throw std::runtime_error(what + " is a symbolic link that leads nowhere (" + std::strerror(errno) + "); refusing to replace it");
  if (::stat(resolved, &st) != 0) throw std::runtime_error(what + ": " + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw std::runtime_error(what + " is a symbolic link to " + kind(st.st_mode) + " (" + resolved + "), not a regular file; refusing to write");
  return resolved;
}

void require_output(const std::string& path, const std::string& flag) {
  const std::string what = flag + " " + path;
  const std::string target = output_target(path, what);
  const std::string dir = folder_of(target);
  struct stat st{};
  if (::stat(dir.c_str(), &st) != 0) throw std::runtime_error(what + ": its folder " + dir + " does not exist");
  if (!S_ISDIR(st.st_mode)) throw std::runtime_error(what + ": " + dir + " is not a folder");
  if (::access(dir.c_str(), W_OK | X_OK) != 0)
    throw std::runtime_error(what + ": cannot write into its folder " + dir + " (" + std::strerror(errno) + ")");
}

void require_input_file(const std::string& path, const std::string& flag) {
  const std::string what = flag + " " + path;
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) throw std::runtime_error(what + ": no such file");
    throw std::runtime_error(what + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) throw std::runtime_error(what + " is " + kind(st.st_mode) + ", not a regular file");
  if (::access(path.c_str(), R_OK) != 0) throw std::runtime_error(what + ": cannot read it (" + std::strerror(errno) + ")");
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa{}, sb{};
  if (::stat(a.c_str(), &sa) != 0 || ::stat(b.c_str(), &sb) != 0) return false;
  return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

void require_distinct(const std::string& output, const std::string& output_flag, const std::string& input,
                      const std::string& input_flag) {
  if (same_file(output, input))
    throw std::runtime_error(output_flag + " " + output + " is the same file as " + input_flag + " " + input +
                             "; refusing to overwrite an input");
}

}  // namespace suhmo::io
