// AtomicFile with POSIX calls: std::ofstream can neither fsync nor create a file exclusively.
#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <stdexcept>

namespace suhmo::io {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what, int err) {
  throw std::runtime_error("cannot write '" + path + "': " + what + ": " + std::strerror(err));
}

// mkstemp's algorithm (random suffix, O_EXCL, retry on a clash) rather than mkstemp itself,
// which creates the file with mode 0600: outputs get 0666 minus the umask like any other file.
int create_unique(const std::string& path, std::string& temp) {
  static constexpr char kAlphabet[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
  thread_local std::mt19937_64 gen{std::random_device{}() ^ (static_cast<std::uint64_t>(::getpid()) << 32)};
  std::uniform_int_distribution<int> pick(0, static_cast<int>(sizeof kAlphabet) - 2);
  for (int attempt = 0; attempt < 100; ++attempt) {
    temp = path + ".tmp-";
    for (int i = 0; i < 6; ++i) temp += kAlphabet[pick(gen)];
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) return fd;
    const int err = errno;
    if (err != EEXIST) fail(path, "cannot create temporary file '" + temp + "'", err);
  }
  fail(path, "cannot create a unique temporary file next to it", EEXIST);
}

std::string parent_dir(const std::string& path) {
  std::string dir = std::filesystem::path(path).parent_path().string();
  return dir.empty() ? "." : dir;
}

// The rename is only durable once the folder's entry reaches the disk.
void sync_dir(const std::string& path) {
  const std::string dir = parent_dir(path);
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    fail(path, "written, but cannot open its folder '" + dir + "' to sync it", err);
  }
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  // EINVAL: the file system cannot sync folders (some FUSE and network ones); nothing to do then.
  if (rc != 0 && err != EINVAL) fail(path, "written, but cannot sync its folder '" + dir + "'", err);
}

}  // namespace

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) { fd_ = create_unique(path_, temp_); }

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) ::unlink(temp_.c_str());
}

void AtomicFile::write(std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail(path_, "write failed", n < 0 ? errno : EIO);
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

void AtomicFile::commit() {
  if (::fsync(fd_) != 0) fail(path_, "fsync failed", errno);
  // close() can report a deferred write error (NFS, quota), so it is checked too.
  const int rc = ::close(fd_);
  const int close_err = errno;
  fd_ = -1;
  if (rc != 0) fail(path_, "close failed", close_err);
  if (std::rename(temp_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    fail(path_, "cannot rename '" + temp_ + "' onto it", err);
  }
  committed_ = true;
  sync_dir(path_);
}

void write_file_atomic(const std::string& path, std::string_view bytes) {
  AtomicFile file(path);
  file.write(bytes);
  file.commit();
}

}  // namespace suhmo::io
