// Checks on the paths a command reads and writes, made before any work so that a bad path
// costs no time and leaves nothing behind:
//
//   * an output may be a new name or an existing regular file; a symlink is followed to the
//     regular file it names (the write replaces that file, never the link); a folder, device,
//     FIFO or socket at the path, or a link that dangles or loops, is refused;
//   * an input must be a regular file: a FIFO or a device would block or stream forever, a
//     folder would fail deep inside a parser with a message that names nothing;
//   * an output must not be one of the inputs (same device and inode, whatever the spelling).
//
// Every error is a std::runtime_error whose message starts with the flag and the path.
#pragma once

#include <string>

namespace suhmo::io {

/// The file a write to `path` replaces: `path` itself, or the regular file its symlinks lead to.
/// Throws naming `what` (e.g. "--out x.npy") when something else sits there.
std::string output_target(const std::string& path, const std::string& what);

/// output_target's checks, plus: the folder it goes into exists and is writable.
void require_output(const std::string& path, const std::string& flag);

/// Throws unless `path` is a regular file (symlinks followed) that can be opened for reading.
void require_input_file(const std::string& path, const std::string& flag);

/// True when both paths exist and are the same file.
bool same_file(const std::string& a, const std::string& b);

/// Throws "OUTPUT_FLAG P is the same file as INPUT_FLAG Q" when same_file(output, input).
void require_distinct(const std::string& output, const std::string& output_flag, const std::string& input,
                      const std::string& input_flag);

/// What sits at `path` in words ("a folder", "a FIFO", "a character device", ...), for messages.
std::string describe_file_type(const std::string& path);

}  // namespace suhmo::io
