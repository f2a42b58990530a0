// Frame-by-frame video encoding with FFmpeg's libavcodec/libavformat: `.mp4` (H.264) and `.webm`
// (VP9), yuv420p, constant frame rate, for `suhmo animate`, `render` and `generate --video`.
//
// The encoder is the build's: for .mp4 FFmpeg's default H.264 encoder (libx264 in Debian 12),
// else its native MPEG-4 Part 2 encoder; for .webm libvpx-vp9, else libvpx (VP8). Which one is
// found is decided at run time, so a missing one is an error before any frame is made
// (video_encoder_for). Quality is set for pictures, not bandwidth: H.264 CRF 18, VP9 CRF 24.
// yuv420p needs an even width and height: an odd last row or column is repeated.
// Frames are encoded as they come (nothing is held in memory) into a temporary file next to the
// output (io::AtomicFile), which close() renames; without close() it is removed.
#pragma once

#include <memory>
#include <string>

#include "raster/image.hpp"

namespace suhmo::media {

/// True for the extensions VideoEncoder writes (.mp4, .webm; case-insensitive).
bool is_video_path(const std::string& path);

/// The encoder VideoEncoder would use for `path` (e.g. "libx264"). Throws std::runtime_error
/// naming the file for an extension that is not a video one or when the build has no encoder.
std::string video_encoder_for(const std::string& path);

class VideoEncoder {
 public:
  /// Opens `path` for frames of width x height at `fps`; throws std::runtime_error naming it.
  VideoEncoder(const std::string& path, int width, int height, double fps = 25);
  ~VideoEncoder();
  VideoEncoder(const VideoEncoder&) = delete;
  VideoEncoder& operator=(const VideoEncoder&) = delete;

  /// Encodes one frame (of the constructor's size).
  void add_frame(const Image& frame);
  /// Flushes the encoder, finishes the container and moves the file to its final name:
  /// finish() then commit().
  void close();
  /// Flushes the encoder and finishes the container under the temporary name, so that a
  /// command with several outputs can complete all of them before committing any.
  void finish();
  /// Moves the finished file to its final name.
  void commit();

  int frames() const { return frames_; }
  const std::string& encoder() const;
  /// The stored frame size (the given one rounded up to even).
  int coded_width() const;
  int coded_height() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int width_, height_, frames_ = 0;
};

}  // namespace suhmo::media
