// Crash-safe, concurrency-safe file output: every user-visible file (checkpoints, .npy, PNG,
// GIF, JSON, CSV) is written through here, so at `path` a reader or a crash only ever sees the
// old file or the complete new one.
//
// The file is written under a unique temporary name in the destination folder (rename is atomic
// only within one file system; unique, so two processes writing the same path never share or
// truncate each other's temporary file), fsync'ed, renamed over `path`, and then the folder is
// fsync'ed so the rename itself survives a power cut. Every failure removes the temporary file.
// What sits at `path` is checked first (io/paths.hpp): a symlink is followed, so the file it
// names is replaced and the link stays; a folder, device, FIFO or socket is refused.
// A SIGINT, SIGTERM or SIGHUP that ends the process removes the temporary files then open, once
// remove_temporary_files_on_signals() has been called (a SIGKILL cannot be caught: its debris
// is a harmless `<path>.tmp-XXXXXX`).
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

#include <cstdint>
#include <string>
#include <string_view>

namespace suhmo::io {

class AtomicFile {
 public:
  /// Creates `<target>.tmp-XXXXXX` (mode 0666 minus the umask) next to the file a write to
  /// `path` replaces (io::output_target). Throws std::runtime_error naming `path` when the
  /// folder is missing or not writable, or something other than a regular file is in the way.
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
  /// Writes all of `bytes` at `offset` (for outputs filled out of order); throws like write().
  void write_at(std::uint64_t offset, std::string_view bytes);
  /// Allocates the file's final size on disk now (posix_fallocate), so a full disk is an error
  /// before the work that would fill it; throws naming `path`.
  void reserve(std::uint64_t size);
  /// fsync, close, rename onto `path`, fsync the folder. On a failure before the rename the
  /// temporary file is removed and an existing `path` is unchanged.
  void commit();

 private:
  std::string path_, target_, temp_;
  int signal_slot_ = -1;
  int fd_ = -1;
  bool committed_ = false;
};

/// Writes `bytes` to `path` through an AtomicFile.
void write_file_atomic(const std::string& path, std::string_view bytes);

/// Installs handlers for SIGINT, SIGTERM and SIGHUP that remove every open AtomicFile's
/// temporary file and then end the process by the same signal (exit status 128 + signal, as
/// without the handler). A command with its own handler (a trainer that saves and stops) can
/// replace it: its writes then finish or are abandoned through the destructor as usual.
void remove_temporary_files_on_signals();

}  // namespace suhmo::io
