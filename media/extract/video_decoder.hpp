// Frame-by-frame decoding of a video (or a still image) to 8-bit gray with FFmpeg.
//
// Matches how the dataset was made (`ffmpeg -i CLIP -f rawvideo -pix_fmt gray -`): the decoder's
// native frames, converted by libswscale to GRAY8 at the native size with FFmpeg's default
// (bicubic) flags; for an RGB still that is the same RGB->gray conversion the CLI applies.
// Single-threaded decoding: extraction is dominated by dlib, and the machine is shared.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace suhmo::media {

struct GrayFrame {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;  // row-major, width * height
  double time = 0;                   // presentation time in seconds
  long index = 0;                    // 0-based decode order
};

class VideoDecoder {
 public:
  /// Opens `path`; throws std::runtime_error naming the file when it cannot be read, is not a
  /// media file FFmpeg recognises, or has no video stream.
  explicit VideoDecoder(const std::string& path);
  ~VideoDecoder();
  VideoDecoder(const VideoDecoder&) = delete;
  VideoDecoder& operator=(const VideoDecoder&) = delete;

  /// Decodes the next frame into `frame`; false at the end of the stream.
  bool next(GrayFrame& frame);

  int width() const;
  int height() const;
  double fps() const;           // container's guess of the frame rate (0 if unknown)
  long estimated_frames() const;  // from the container (0 if unknown), for progress bars
  const std::string& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace suhmo::media
