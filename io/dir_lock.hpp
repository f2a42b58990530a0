// An exclusive lock on a folder (a run directory) for as long as the object lives, so that two
// processes never write the same run: flock(2) on FOLDER/lock, which holds the holder's pid for
// the message the next one gets. The kernel drops the lock when the process ends, however it
// ends (a SIGKILL leaves no stale lock, only the small file).
#pragma once

#include <string>

namespace suhmo::io {

class DirectoryLock {
 public:
  /// Locks `dir` (which must exist). Throws std::runtime_error naming `dir` and the holder's pid
  /// when another process holds the lock, or naming the lock file when it cannot be made.
  explicit DirectoryLock(const std::string& dir);
  ~DirectoryLock();
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

  static std::string lock_path(const std::string& dir) { return dir + "/lock"; }

 private:
  int fd_ = -1;
};

}  // namespace suhmo::io
