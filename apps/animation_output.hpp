// Where the commands send animation frames: an animated .gif (media/gif.hpp) or an .mp4 / .webm
// video (media/extract/video_encoder.hpp, when the build has FFmpeg). One place for `animate`,
// `render` and `generate`, so the three accept the same names and refuse the same inputs.
#pragma once

#include <memory>
#include <string>

#include "raster/image.hpp"

namespace suhmo::cli {

/// .gif, .mp4 or .webm (case-insensitive).
bool is_animation_path(const std::string& path);

/// Everything that can be known before the frames are made: the extension, that the build has
/// an encoder for it, and (for a GIF) the size limit. Throws std::runtime_error naming `path`
/// (prefixed with `flag`, e.g. "--out") so the command fails before any output is written.
void check_animation_output(const std::string& flag, const std::string& path, long long width, long long height,
                            long long frames);

class AnimationOutput {
 public:
  /// Opens `path` (checked by check_animation_output first) for width x height frames at `fps`.
  AnimationOutput(const std::string& path, int width, int height, double fps);
  ~AnimationOutput();
  AnimationOutput(const AnimationOutput&) = delete;
  AnimationOutput& operator=(const AnimationOutput&) = delete;

  void add_frame(const media::Image& frame);
  /// Finishes the file and renames it to `path`; without it nothing is left behind.
  void close();
  /// Finishes the file under its temporary name (where encoding can still fail)...
  void finish();
  /// ...and renames it to `path`: a command with several outputs finishes all before any commit.
  void commit();
  /// What was written, e.g. "GIF, adaptive palette" or "H.264 video (libx264), yuv420p".
  std::string description() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace suhmo::cli
