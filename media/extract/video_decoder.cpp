// FFmpeg decoding to GRAY8 (see video_decoder.hpp).
#include "media/extract/video_decoder.hpp"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
}

#include "media/extract/av_error.hpp"

namespace suhmo::media {

namespace {

// Distinguishes "cannot read" (missing, permissions, a folder) from "not a video" for the error.
void check_readable(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw std::runtime_error("cannot read " + path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) throw std::runtime_error("cannot read " + path + ": it is a directory");
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw std::runtime_error("cannot read " + path + ": permission denied or unreadable");
}
}  // namespace

struct VideoDecoder::Impl {
  std::string path;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  SwsContext* sws = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* frame = nullptr;
  int stream = -1;
  bool flushing = false, finished = false;
  long decoded = 0;
  double fps = 0;

  ~Impl() {
    sws_freeContext(sws);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    avformat_close_input(&format);
  }

  [[noreturn]] void fail(const std::string& what) const { throw std::runtime_error("cannot decode " + path + ": " + what); }

  void open() {
    check_readable(path);
    av_log_set_level(AV_LOG_FATAL);  // errors are reported by our exceptions, with FFmpeg's reason
    if (int rc = avformat_open_input(&format, path.c_str(), nullptr, nullptr); rc < 0)
      throw std::runtime_error("cannot open " + path + ": not a video or image FFmpeg recognises (" + av_error(rc) + ")");
    if (int rc = avformat_find_stream_info(format, nullptr); rc < 0) fail("no stream information (" + av_error(rc) + ")");
    const AVCodec* decoder = nullptr;
    stream = av_find_best_stream(format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
    if (stream < 0 || decoder == nullptr) throw std::runtime_error("cannot decode " + path + ": it has no video stream");
    AVStream* st = format->streams[stream];
    codec = avcodec_alloc_context3(decoder);
    if (codec == nullptr) throw std::bad_alloc();
    if (int rc = avcodec_parameters_to_context(codec, st->codecpar); rc < 0) fail(av_error(rc));
    codec->thread_count = 1;
    if (int rc = avcodec_open2(codec, decoder, nullptr); rc < 0) fail("cannot open the decoder (" + av_error(rc) + ")");
    if (codec->width <= 0 || codec->height <= 0) fail("the video has no frame size");
    const AVRational rate = av_guess_frame_rate(format, st, nullptr);
    fps = rate.num > 0 && rate.den > 0 ? av_q2d(rate) : 0.0;
    packet = av_packet_alloc();
    frame = av_frame_alloc();
    if (packet == nullptr || frame == nullptr) throw std::bad_alloc();
  }

  // Pulls the next decoded frame from the codec, feeding packets as needed.
  bool receive() {
    while (!finished) {
      const int rc = avcodec_receive_frame(codec, frame);
      if (rc == 0) return true;
      if (rc == AVERROR_EOF) {
        finished = true;
        break;
      }
      if (rc != AVERROR(EAGAIN)) fail(av_error(rc));
      if (flushing) {
        finished = true;
        break;
      }
      feed();
    }
    return false;
  }

  void feed() {
    while (true) {
      const int rc = av_read_frame(format, packet);
      if (rc < 0) {  // end of file (or a read error, treated as the end, as ffmpeg does)
        flushing = true;
        avcodec_send_packet(codec, nullptr);
        return;
      }
      const bool ours = packet->stream_index == stream;
      int sent = ours ? avcodec_send_packet(codec, packet) : 0;
      av_packet_unref(packet);
      if (ours) {
        if (sent < 0 && sent != AVERROR(EAGAIN) && sent != AVERROR_INVALIDDATA) fail(av_error(sent));
        return;
      }
    }
  }

  void convert(GrayFrame& out) {
    sws = sws_getCachedContext(sws, frame->width, frame->height, static_cast<AVPixelFormat>(frame->format), frame->width,
                               frame->height, AV_PIX_FMT_GRAY8, SWS_BICUBIC, nullptr, nullptr, nullptr);
    if (sws == nullptr) fail("unsupported pixel format");
    out.width = frame->width;
    out.height = frame->height;
    out.pixels.resize(static_cast<size_t>(out.width) * out.height);
    uint8_t* dst[4] = {out.pixels.data(), nullptr, nullptr, nullptr};
    int dst_stride[4] = {out.width, 0, 0, 0};
    sws_scale(sws, frame->data, frame->linesize, 0, frame->height, dst, dst_stride);
    const AVStream* st = format->streams[stream];
    const int64_t pts = frame->best_effort_timestamp;
    const int64_t start = st->start_time != AV_NOPTS_VALUE ? st->start_time : 0;
    out.time = pts != AV_NOPTS_VALUE ? static_cast<double>(pts - start) * av_q2d(st->time_base)
                                     : (fps > 0 ? decoded / fps : static_cast<double>(decoded));
    out.index = decoded++;
  }
};

VideoDecoder::VideoDecoder(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->open();
}

VideoDecoder::~VideoDecoder() = default;

bool VideoDecoder::next(GrayFrame& frame) {
  if (!impl_->receive()) return false;
  impl_->convert(frame);
  av_frame_unref(impl_->frame);
  return true;
}

int VideoDecoder::width() const { return impl_->codec->width; }
int VideoDecoder::height() const { return impl_->codec->height; }
double VideoDecoder::fps() const { return impl_->fps; }
const std::string& VideoDecoder::path() const { return impl_->path; }

long VideoDecoder::estimated_frames() const {
  const AVStream* st = impl_->format->streams[impl_->stream];
  if (st->nb_frames > 0) return static_cast<long>(st->nb_frames);
  if (impl_->format->duration > 0 && impl_->fps > 0)
    return static_cast<long>(static_cast<double>(impl_->format->duration) / AV_TIME_BASE * impl_->fps);
  return 0;
}

}  // namespace suhmo::media
