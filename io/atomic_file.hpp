// Crash-safe, concurrency-safe file output: every user-visible file (checkpoints, .npy, PNG,
// GIF, JSON, CSV) is written through here, so at `path` a reader or a crash only ever sees the
// old file or the complete new one.
//
// The file is written under a unique temporary name in the destination folder (rename is atomic
// only within one file system; unique, so two processes writing the same path never share or
// truncate each other's temporary file), fsync'ed, renamed over `path`, and then the folder is
// fsync'ed so the rename itself survives a power cut. Every failure removes the temporary file.
//
// Why a folder of its own: the writers sit in data/, media/, nn/ and apps/, and nn/ must not
// depend on data/ or media/. io/ depends on nothing else in suhmo, so every layer can use it.
//
//   write_file_atomic(path, bytes);   // the whole file at once
//
//   AtomicFile out(path);             // or in pieces (e.g. a GIF encoder writing to out.fd())
//   out.write(header); out.write(body);
//   out.commit();                     // without it the destructor removes the temporary file
#pragma once

#include <string>
#include <string_view>

namespace suhmo::io {

class AtomicFile {
 public:
  /// Creates `<path>.tmp-XXXXXX` (mode 0666 minus the umask) next to `path`. Throws
  /// std::runtime_error naming `path` when the folder is missing or not writable.
  explicit AtomicFile(std::string path);
  /// Removes the temporary file unless commit() succeeded.
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_; }
  /// The temporary file's descriptor, for encoders that write themselves (pass them a dup()).
  int fd() const { return fd_; }
  /// True once the rename happened (a later failure to sync the folder leaves the new file).
  bool committed() const { return committed_; }

  /// Appends all of `bytes`; throws naming `path` on a short write (disk full, file too large).
  void write(std::string_view bytes);
  /// fsync, close, rename onto `path`, fsync the folder. On a failure before the rename the
  /// temporary file is removed and an existing `path` is unchanged.
  void commit();

 private:
  std::string path_, temp_;
  int fd_ = -1;
  bool committed_ = false;
};

/// Writes `bytes` to `path` through an AtomicFile.
void write_file_atomic(const std::string& path, std::string_view bytes);

}  // namespace suhmo::io
