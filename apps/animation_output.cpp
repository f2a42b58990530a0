// GIF or video output of animation frames (see animation_output.hpp).
#include "apps/animation_output.hpp"

#include <optional>
#include <stdexcept>

#include "media/gif.hpp"
#include "media/image_io.hpp"

#ifdef SUHMO_HAVE_EXTRACT
#include "media/extract/video_encoder.hpp"
#endif

namespace suhmo::cli {

namespace {
bool is_gif(const std::string& path) { return media::lower_extension(path) == ".gif"; }
bool is_video(const std::string& path) {
  const std::string ext = media::lower_extension(path);
  return ext == ".mp4" || ext == ".webm";
}
}  // namespace

bool is_animation_path(const std::string& path) { return is_gif(path) || is_video(path); }

void check_animation_output(const std::string& flag, const std::string& path, long long width, long long height,
                            long long frames) {
  const std::string ext = media::lower_extension(path);
  try {
    if (is_gif(path)) {
#ifndef SUHMO_HAVE_GIFLIB
      throw std::runtime_error("cannot write GIF " + path + ": suhmo was built without giflib (SUHMO_WITH_MEDIA=OFF)");
#endif
      media::check_gif_size(path, width, height, frames);
    } else if (is_video(path)) {
#ifdef SUHMO_HAVE_EXTRACT
      media::video_encoder_for(path);
#else
      throw std::runtime_error("cannot write video " + path + ": suhmo was built without FFmpeg (SUHMO_WITH_MEDIA=OFF)");
#endif
    } else {
      throw std::runtime_error("'" + path + "': unknown extension '" + ext + "' (use .gif, .mp4 or .webm)");
    }
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(flag + " " + e.what());
  }
}

struct AnimationOutput::Impl {
  std::optional<media::GifWriter> gif;
#ifdef SUHMO_HAVE_EXTRACT
  std::optional<media::VideoEncoder> video;
#endif
};

AnimationOutput::AnimationOutput(const std::string& path, int width, int height, double fps)
    : impl_(std::make_unique<Impl>()) {
  if (is_gif(path)) {
    impl_->gif.emplace(path, width, height, media::gif_delay_for_fps(fps));
    return;
  }
#ifdef SUHMO_HAVE_EXTRACT
  if (is_video(path)) {
    impl_->video.emplace(path, width, height, fps);
    return;
  }
#endif
  throw std::runtime_error("cannot write " + path + ": not a .gif, .mp4 or .webm this build can write");
}

AnimationOutput::~AnimationOutput() = default;

void AnimationOutput::add_frame(const media::Image& frame) {
  if (impl_->gif) return impl_->gif->add_frame(frame);
#ifdef SUHMO_HAVE_EXTRACT
  impl_->video->add_frame(frame);
#endif
}

void AnimationOutput::close() {
  finish();
  commit();
}

void AnimationOutput::finish() {
  if (impl_->gif) return impl_->gif->finish();
#ifdef SUHMO_HAVE_EXTRACT
  impl_->video->finish();
#endif
}

void AnimationOutput::commit() {
  if (impl_->gif) return impl_->gif->commit();
#ifdef SUHMO_HAVE_EXTRACT
  impl_->video->commit();
#endif
}

std::string AnimationOutput::description() const {
  if (impl_->gif) return std::string("GIF, ") + (impl_->gif->adaptive() ? "adaptive palette, dithered" : "fixed palette");
#ifdef SUHMO_HAVE_EXTRACT
  const std::string& e = impl_->video->encoder();
  const std::string kind = e == "libx264" ? "H.264" : e == "libvpx-vp9" ? "VP9" : e == "libvpx" ? "VP8" : e == "mpeg4" ? "MPEG-4 Part 2" : e;
  return kind + " video (" + e + "), yuv420p, " + std::to_string(impl_->video->coded_width()) + "x" +
         std::to_string(impl_->video->coded_height());
#else
  return "";
#endif
}

}  // namespace suhmo::cli
