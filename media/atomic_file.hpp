// Write-to-temp-then-rename, so a crash or an error never leaves a half-written output under
// the final name (a reader either sees the old file, or the complete new one).
//
//   AtomicFile out(path);            // picks "<path>.tmp-<pid>-<n>" in the same folder
//   write_something(out.temp_path());
//   out.commit();                    // rename(temp, path); without it the temp is removed
#pragma once

#include <string>

namespace suhmo::media {

class AtomicFile {
 public:
  explicit AtomicFile(std::string final_path);
  ~AtomicFile();  // removes the temp file unless committed
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::string& temp_path() const { return temp_; }
  const std::string& final_path() const { return final_; }
  /// Renames the temp file onto the final path; throws std::runtime_error naming both on failure.
  void commit();

 private:
  std::string final_, temp_;
  bool committed_ = false;
};

/// Lower-cased extension including the dot (".png"), or "" when there is none.
std::string lower_extension(const std::string& path);

}  // namespace suhmo::media
