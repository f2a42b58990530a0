// FFmpeg encoding of RGB frames to .mp4 / .webm (see video_encoder.hpp).
#include "media/extract/video_encoder.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "io/atomic_file.hpp"
#include "media/extract/av_error.hpp"
#include "media/image_io.hpp"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/imgutils.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

namespace suhmo::media {

namespace {

// Encoders in order of preference per container.
const AVCodec* find_encoder(const std::string& ext) {
  if (ext == ".mp4") {
    if (const AVCodec* c = avcodec_find_encoder(AV_CODEC_ID_H264)) return c;
    return avcodec_find_encoder(AV_CODEC_ID_MPEG4);
  }
  if (ext == ".webm") {
    if (const AVCodec* c = avcodec_find_encoder(AV_CODEC_ID_VP9)) return c;
    return avcodec_find_encoder(AV_CODEC_ID_VP8);
  }
  return nullptr;
}

const AVCodec* checked_encoder(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (!is_video_path(path))
    throw std::runtime_error("cannot write video " + path + ": unknown extension '" + ext + "' (use .mp4 or .webm)");
  const AVCodec* c = find_encoder(ext);
  if (c == nullptr)
    throw std::runtime_error("cannot write video " + path + ": this FFmpeg build has no " +
                             (ext == ".mp4" ? "H.264 or MPEG-4" : "VP9 or VP8") + " encoder");
  return c;
}

}  // namespace

bool is_video_path(const std::string& path) {
  const std::string ext = lower_extension(path);
  return ext == ".mp4" || ext == ".webm";
}

std::string video_encoder_for(const std::string& path) { return checked_encoder(path)->name; }

struct VideoEncoder::Impl {
  io::AtomicFile file;  // declared first: destroyed last, after FFmpeg has closed its handle
  std::string encoder;
  AVFormatContext* format = nullptr;
  AVCodecContext* codec = nullptr;
  AVStream* stream = nullptr;
  SwsContext* sws = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  std::vector<std::uint8_t> rgb;  // one frame, coded size, RGB24
  int coded_w = 0, coded_h = 0;

  explicit Impl(const std::string& path) : file(path) {}
  ~Impl() {
    sws_freeContext(sws);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&codec);
    if (format != nullptr) {
      if (format->pb != nullptr) avio_closep(&format->pb);
      avformat_free_context(format);
    }
  }
  [[noreturn]] void fail(const std::string& what, int code) const {
    throw std::runtime_error("cannot write video " + file.path() + ": " + what + " (" + av_error(code) + ")");
  }

  // Sends `f` (null: flush) and writes every packet the encoder has ready.
  void encode(AVFrame* f) {
    if (int rc = avcodec_send_frame(codec, f); rc < 0) fail("encoding", rc);
    while (true) {
      const int rc = avcodec_receive_packet(codec, packet);
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return;
      if (rc < 0) fail("encoding", rc);
      av_packet_rescale_ts(packet, codec->time_base, stream->time_base);
      packet->stream_index = stream->index;
      const int w = av_interleaved_write_frame(format, packet);  // takes the packet's reference
      if (w < 0) fail("writing", w);
    }
  }
};

VideoEncoder::VideoEncoder(const std::string& path, int width, int height, double fps) : width_(width), height_(height) {
  const AVCodec* enc = checked_encoder(path);  // before creating anything
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192)
    throw std::runtime_error("cannot write video " + path + ": bad frame size " + std::to_string(width) + "x" + std::to_string(height));
  if (!(fps > 0) || !std::isfinite(fps)) throw std::runtime_error("cannot write video " + path + ": fps must be positive");
  av_log_set_level(AV_LOG_FATAL);  // our exceptions carry FFmpeg's reason
  impl_ = std::make_unique<Impl>(path);
  Impl& m = *impl_;
  m.encoder = enc->name;
  m.coded_w = width + width % 2;
  m.coded_h = height + height % 2;
  // The container is chosen from the final name (the temporary one ends in .tmp-XXXXXX).
  if (int rc = avformat_alloc_output_context2(&m.format, nullptr, nullptr, path.c_str()); rc < 0 || m.format == nullptr)
    m.fail("no container for this name", rc);
  m.stream = avformat_new_stream(m.format, nullptr);
  m.codec = avcodec_alloc_context3(enc);
  m.packet = av_packet_alloc();
  m.frame = av_frame_alloc();
  if (m.stream == nullptr || m.codec == nullptr || m.packet == nullptr || m.frame == nullptr) throw std::bad_alloc();
  const AVRational rate = av_d2q(fps, 100000);
  m.codec->width = m.coded_w;
  m.codec->height = m.coded_h;
  m.codec->pix_fmt = AV_PIX_FMT_YUV420P;
  m.codec->framerate = rate;
  m.codec->time_base = av_inv_q(rate);
  m.codec->gop_size = 50;
  m.codec->thread_count = 1;  // the machine is shared with training; small frames encode fast anyway
  // swscale's RGB -> YUV is BT.601, limited range; say so, so players convert back the same way.
  m.codec->color_range = AVCOL_RANGE_MPEG;
  m.codec->colorspace = AVCOL_SPC_SMPTE170M;
  m.codec->color_primaries = AVCOL_PRI_SMPTE170M;
  m.codec->color_trc = AVCOL_TRC_SMPTE170M;
  if (m.format->oformat->flags & AVFMT_GLOBALHEADER) m.codec->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  AVDictionary* options = nullptr;
  const std::string name = enc->name;
  if (name == "libx264") {
    av_dict_set(&options, "crf", "18", 0);
    av_dict_set(&options, "preset", "medium", 0);
  } else if (name == "libvpx-vp9" || name == "libvpx") {
    m.codec->bit_rate = 0;
    av_dict_set(&options, "crf", "24", 0);
    av_dict_set(&options, "cpu-used", "4", 0);
  } else {  // mpeg4 and others: a fixed quantiser
    m.codec->flags |= AV_CODEC_FLAG_QSCALE;
    m.codec->global_quality = FF_QP2LAMBDA * 3;
  }
  const int opened = avcodec_open2(m.codec, enc, &options);
  av_dict_free(&options);
  if (opened < 0) m.fail("cannot open the " + name + " encoder", opened);
  if (int rc = avcodec_parameters_from_context(m.stream->codecpar, m.codec); rc < 0) m.fail("stream parameters", rc);
  m.stream->time_base = m.codec->time_base;
  m.stream->avg_frame_rate = rate;
  if (int rc = avio_open(&m.format->pb, m.file.temp_path().c_str(), AVIO_FLAG_WRITE); rc < 0) m.fail("cannot open", rc);
  if (int rc = avformat_write_header(m.format, nullptr); rc < 0) m.fail("header", rc);
  m.frame->format = AV_PIX_FMT_YUV420P;
  m.frame->width = m.coded_w;
  m.frame->height = m.coded_h;
  if (int rc = av_frame_get_buffer(m.frame, 0); rc < 0) m.fail("frame buffer", rc);
  m.sws = sws_getContext(m.coded_w, m.coded_h, AV_PIX_FMT_RGB24, m.coded_w, m.coded_h, AV_PIX_FMT_YUV420P, SWS_BICUBIC,
                         nullptr, nullptr, nullptr);
  if (m.sws == nullptr) throw std::runtime_error("cannot write video " + path + ": no RGB to yuv420p conversion");
  m.rgb.resize(static_cast<size_t>(m.coded_w) * m.coded_h * 3);
}

VideoEncoder::~VideoEncoder() = default;

const std::string& VideoEncoder::encoder() const { return impl_->encoder; }
int VideoEncoder::coded_width() const { return impl_->coded_w; }
int VideoEncoder::coded_height() const { return impl_->coded_h; }

void VideoEncoder::add_frame(const Image& image) {
  if (!impl_ || impl_->format == nullptr) throw std::logic_error("VideoEncoder: already closed");
  if (image.width() != width_ || image.height() != height_)
    throw std::invalid_argument("VideoEncoder: frame size differs from the video's");
  Impl& m = *impl_;
  for (int y = 0; y < m.coded_h; ++y)
    for (int x = 0; x < m.coded_w; ++x) {
      const Rgb p = image.at(std::min(x, width_ - 1), std::min(y, height_ - 1));
      std::uint8_t* q = &m.rgb[(static_cast<size_t>(y) * m.coded_w + x) * 3];
      q[0] = static_cast<std::uint8_t>(std::lround(std::clamp(p.r, 0.f, 1.f) * 255));
      q[1] = static_cast<std::uint8_t>(std::lround(std::clamp(p.g, 0.f, 1.f) * 255));
      q[2] = static_cast<std::uint8_t>(std::lround(std::clamp(p.b, 0.f, 1.f) * 255));
    }
  if (int rc = av_frame_make_writable(m.frame); rc < 0) m.fail("frame buffer", rc);
  const std::uint8_t* src[1] = {m.rgb.data()};
  const int stride[1] = {3 * m.coded_w};
  sws_scale(m.sws, src, stride, 0, m.coded_h, m.frame->data, m.frame->linesize);
  m.frame->pts = frames_;
  m.encode(m.frame);
  ++frames_;
}

void VideoEncoder::close() {
  finish();
  commit();
}

void VideoEncoder::commit() {
  if (!impl_ || impl_->format != nullptr) throw std::logic_error("VideoEncoder: commit() before finish()");
  impl_->file.commit();
}

void VideoEncoder::finish() {
  if (!impl_ || impl_->format == nullptr) throw std::logic_error("VideoEncoder: already closed");
  Impl& m = *impl_;
  if (frames_ == 0) throw std::runtime_error("cannot write video " + m.file.path() + ": no frames");
  m.encode(nullptr);
  if (int rc = av_write_trailer(m.format); rc < 0) m.fail("trailer", rc);
  if (int rc = avio_closep(&m.format->pb); rc < 0) m.fail("closing", rc);
  avformat_free_context(m.format);
  m.format = nullptr;
}

}  // namespace suhmo::media
