// AtomicFile with POSIX calls: std::ofstream can neither fsync nor create a file exclusively.
#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <stdexcept>

#include "io/paths.hpp"

namespace suhmo::io {

namespace {

// The temporary files open now, for the signal handler: fixed slots, so that the handler reads
// them without locks or allocation (async-signal-safe). A slot is Ready only once its path is
// complete. More simultaneous files than slots only lose the clean-up on a signal.
enum SlotState : int { kFree = 0, kFilling = 1, kReady = 2 };
struct TempSlot {
  std::atomic<int> state{kFree};
  char path[PATH_MAX];
};
constexpr int kTempSlots = 64;
TempSlot g_temp_slots[kTempSlots];

int register_temp(const std::string& temp) {
  if (temp.size() >= PATH_MAX) return -1;
  for (int i = 0; i < kTempSlots; ++i) {
    int expected = kFree;
    if (g_temp_slots[i].state.compare_exchange_strong(expected, kFilling)) {
      std::memcpy(g_temp_slots[i].path, temp.c_str(), temp.size() + 1);
      g_temp_slots[i].state.store(kReady);
      return i;
    }
  }
  return -1;
}

void unregister_temp(int& slot) {
  if (slot >= 0) g_temp_slots[slot].state.store(kFree);
  slot = -1;
}

extern "C" void remove_temps_and_reraise(int sig) {
  for (TempSlot& s : g_temp_slots)
    if (s.state.load() == kReady) ::unlink(s.path);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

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

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  target_ = output_target(path_, "cannot write '" + path_ + "'");
  fd_ = create_unique(target_, temp_);
  signal_slot_ = register_temp(temp_);
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_) ::unlink(temp_.c_str());
  unregister_temp(signal_slot_);
}

void AtomicFile::write(std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail(path_, "write failed", n < 0 ? errno : EIO);
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

void AtomicFile::write_at(std::uint64_t offset, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::pwrite(fd_, bytes.data(), bytes.size(), static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail(path_, "write failed", n < 0 ? errno : EIO);
    bytes.remove_prefix(static_cast<std::size_t>(n));
    offset += static_cast<std::uint64_t>(n);
  }
}

void AtomicFile::reserve(std::uint64_t size) {
  const int rc = ::posix_fallocate(fd_, 0, static_cast<off_t>(size));
  // Without fallocate support the space is found when it is written; a limit or a full disk is not.
  if (rc == EOPNOTSUPP || rc == EINVAL) {
    if (::ftruncate(fd_, static_cast<off_t>(size)) != 0) fail(path_, "cannot extend it to " + std::to_string(size) + " bytes", errno);
  } else if (rc != 0) {
    fail(path_, "cannot allocate " + std::to_string(size) + " bytes for it", rc);
  }
}

void AtomicFile::commit() {
  if (::fsync(fd_) != 0) fail(path_, "fsync failed", errno);
  // close() can report a deferred write error (NFS, quota), so it is checked too.
  const int rc = ::close(fd_);
  const int close_err = errno;
  fd_ = -1;
  if (rc != 0) fail(path_, "close failed", close_err);
  if (std::rename(temp_.c_str(), target_.c_str()) != 0) {
    const int err = errno;
    fail(path_, "cannot rename '" + temp_ + "' onto it", err);
  }
  committed_ = true;
  unregister_temp(signal_slot_);
  sync_dir(target_);
}

void remove_temporary_files_on_signals() {
  struct sigaction sa{};
  sa.sa_handler = remove_temps_and_reraise;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(sig, &sa, nullptr);
}

void write_file_atomic(const std::string& path, std::string_view bytes) {
  AtomicFile file(path);
  file.write(bytes);
  file.commit();
}

}  // namespace suhmo::io
