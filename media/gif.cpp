// GIF writer: fixed or adaptive palette, changed-rectangle frames, giflib encoding (see gif.hpp). When the build has no
// giflib (SUHMO_HAVE_GIFLIB undefined: media support off), the writer throws on construction.
#include "media/gif.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <vector>

#include "io/atomic_file.hpp"
#include "media/palette.hpp"

#ifdef SUHMO_HAVE_GIFLIB
#include <gif_lib.h>
#include <unistd.h>

#include <cerrno>
#endif

namespace suhmo::media {

namespace {
constexpr int kLevelsR = 6, kLevelsG = 7, kLevelsB = 6;
constexpr int kCube = kLevelsR * kLevelsG * kLevelsB;  // 252
constexpr std::array<float, 4> kGreys{0.2f, 0.4f, 0.6f, 0.8f};

int level(float v, int levels) { return static_cast<int>(std::lround(std::clamp(v, 0.f, 1.f) * (levels - 1))); }
float level_value(int l, int levels) { return static_cast<float>(l) / (levels - 1); }
float sq(float v) { return v * v; }
}  // namespace

const std::array<std::array<std::uint8_t, 3>, 256>& gif_palette() {
  static const auto palette = [] {
    std::array<std::array<std::uint8_t, 3>, 256> p{};
    auto q = [](float v) { return static_cast<std::uint8_t>(std::lround(v * 255.f)); };
    for (int r = 0; r < kLevelsR; ++r)
      for (int g = 0; g < kLevelsG; ++g)
        for (int b = 0; b < kLevelsB; ++b)
          p[(r * kLevelsG + g) * kLevelsB + b] = {q(level_value(r, kLevelsR)), q(level_value(g, kLevelsG)),
                                                  q(level_value(b, kLevelsB))};
    for (size_t i = 0; i < kGreys.size(); ++i) p[kCube + i] = {q(kGreys[i]), q(kGreys[i]), q(kGreys[i])};
    return p;
  }();
  return palette;
}

std::uint8_t palette_index(Rgb c) {
  const int r = level(c.r, kLevelsR), g = level(c.g, kLevelsG), b = level(c.b, kLevelsB);
  const float cube_err = sq(c.r - level_value(r, kLevelsR)) + sq(c.g - level_value(g, kLevelsG)) +
                         sq(c.b - level_value(b, kLevelsB));
  int best = (r * kLevelsG + g) * kLevelsB + b;
  float best_err = cube_err;
  // Anti-aliased edges of dark lines on white are greys the cube approximates poorly.
  for (size_t i = 0; i < kGreys.size(); ++i) {
    const float e = sq(c.r - kGreys[i]) + sq(c.g - kGreys[i]) + sq(c.b - kGreys[i]);
    if (e < best_err) best_err = e, best = kCube + static_cast<int>(i);
  }
  return static_cast<std::uint8_t>(best);
}

int gif_delay_for_fps(double fps) {
  if (!(fps > 0) || !std::isfinite(fps)) throw std::invalid_argument("gif: fps must be positive");
  return std::max(2, static_cast<int>(std::lround(100.0 / fps)));
}

void check_gif_size(const std::string& path, long long width, long long height, long long frames) {
  if (width > 0 && height > 0 && frames > 0 && width * height > kMaxGifPixelFrames / frames)
    throw std::runtime_error("cannot write GIF " + path + ": " + std::to_string(width) + "x" + std::to_string(height) + " x " +
                             std::to_string(frames) + " frames is over the GIF limit of " + std::to_string(kMaxGifPixelFrames) +
                             " pixel-frames; write an .mp4 instead");
}

bool is_line_drawing(const Image& frame) {
  if (frame.empty()) return true;
  Image mapped(frame.width(), frame.height());
  const auto& pal = gif_palette();
  for (int y = 0; y < frame.height(); ++y)
    for (int x = 0; x < frame.width(); ++x) {
      const auto& e = pal[palette_index(frame.at(x, y))];
      mapped.at(x, y) = {e[0] / 255.f, e[1] / 255.f, e[2] / 255.f};
    }
  return psnr_db(frame, mapped) >= kLineDrawingMinPsnrDb;
}

#ifdef SUHMO_HAVE_GIFLIB

namespace {
// With the adaptive palette the last entry is kept for "unchanged since the previous frame".
constexpr int kTransparent = 255;
// A pixel whose shown colour is this close (RGB distance, [0, 1] units) to its new value keeps
// it (floyd_steinberg's `previous`): about 4 levels of 255 per channel. Measured on a 100-frame
// animation of the photo fixture: 22 % smaller than re-dithering every frame, 0.1 dB lower PSNR.
constexpr float kKeepTolerance = 0.03f;
}  // namespace

struct GifWriter::Impl {
  io::AtomicFile file;
  GifFileType* gif = nullptr;
  std::optional<PaletteMap> map;      // adaptive palette (photographs)
  std::vector<std::uint8_t> canvas;   // what a viewer shows after the last frame (palette indices)
  std::vector<std::uint8_t> indices;  // the current frame
  explicit Impl(const std::string& path) : file(path) {}
  ~Impl() {
    int err = 0;
    if (gif != nullptr) EGifCloseFile(gif, &err);
  }
  [[noreturn]] void fail(const char* what, int code) const {
    throw std::runtime_error("cannot write GIF " + file.path() + ": " + what + " (" +
                             (GifErrorString(code) ? GifErrorString(code) : "unknown error") + ")");
  }
};

namespace {
void put_loop_extension(GifFileType* gif) {
  // NETSCAPE2.0 application extension: sub-block {1, loop count lo, hi}; 0 = loop forever.
  static const unsigned char app[] = {'N', 'E', 'T', 'S', 'C', 'A', 'P', 'E', '2', '.', '0'};
  static const unsigned char loop[] = {1, 0, 0};
  if (EGifPutExtensionLeader(gif, APPLICATION_EXT_FUNC_CODE) == GIF_ERROR ||
      EGifPutExtensionBlock(gif, sizeof app, app) == GIF_ERROR ||
      EGifPutExtensionBlock(gif, sizeof loop, loop) == GIF_ERROR || EGifPutExtensionTrailer(gif) == GIF_ERROR)
    throw std::runtime_error("loop extension");
}
}  // namespace

GifWriter::GifWriter(const std::string& path, int width, int height, int delay_cs, bool loop, GifColours colours)
    : impl_(std::make_unique<Impl>(path)), width_(width), height_(height), delay_cs_(delay_cs), loop_(loop), colours_(colours) {
  if (width <= 0 || height <= 0 || width > 65535 || height > 65535)
    throw std::invalid_argument("cannot write GIF " + path + ": bad size");
  // giflib closes the descriptor it is given; a duplicate keeps the AtomicFile's own open for
  // the fsync in commit().
  const int fd = ::dup(impl_->file.fd());
  if (fd < 0) throw std::runtime_error("cannot write GIF " + path + ": " + std::strerror(errno));
  int err = 0;
  impl_->gif = EGifOpenFileHandle(fd, &err);  // owns fd from here on; EGifCloseFile closes it
  if (impl_->gif == nullptr) {
    ::close(fd);
    impl_->fail("cannot create file", err);
  }
  // The screen descriptor (with the global palette) is written with the first frame, which
  // decides the palette.
}

GifWriter::~GifWriter() = default;

void GifWriter::add_frame(const Image& frame) {
  if (!impl_ || impl_->gif == nullptr) throw std::logic_error("GifWriter: already closed");
  if (frame.width() != width_ || frame.height() != height_)
    throw std::invalid_argument("GifWriter: frame size differs from the GIF's");
  GifFileType* gif = impl_->gif;
  const size_t n = static_cast<size_t>(width_) * height_;
  if (frames_ == 0) {
    adaptive_ = colours_ == GifColours::kAdaptive || (colours_ == GifColours::kAuto && !is_line_drawing(frame));
    std::vector<GifColorType> table(256);
    if (adaptive_) {
      // White and the frame counter's dark grey exactly; black for the panel separators' ends.
      const Rgb reserved[] = {kWhite, kBlack, {0.15f, 0.15f, 0.15f}};
      std::vector<Rgb8> pal = median_cut_palette(frame, kTransparent, reserved);
      for (size_t i = 0; i < pal.size(); ++i) table[i] = {pal[i][0], pal[i][1], pal[i][2]};
      impl_->map.emplace(std::move(pal));
    } else {
      for (int i = 0; i < 256; ++i) table[i] = {gif_palette()[i][0], gif_palette()[i][1], gif_palette()[i][2]};
    }
    ColorMapObject* map = GifMakeMapObject(256, table.data());
    if (map == nullptr) throw std::bad_alloc();
    EGifSetGifVersion(gif, true);  // GIF89a: needed for the extensions
    const int rc = EGifPutScreenDesc(gif, width_, height_, 8, 0, map);
    GifFreeMapObject(map);  // EGifPutScreenDesc keeps its own copy
    if (rc == GIF_ERROR) impl_->fail("screen descriptor", gif->Error);
    if (loop_) {
      try {
        put_loop_extension(gif);
      } catch (const std::runtime_error& e) {
        impl_->fail(e.what(), gif->Error);
      }
    }
  }

  std::vector<std::uint8_t>& idx = impl_->indices;
  if (adaptive_) {
    floyd_steinberg(frame, *impl_->map, idx, frames_ > 0 ? &impl_->canvas : nullptr, kKeepTolerance);
  } else {
    idx.resize(n);
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x) idx[static_cast<size_t>(y) * width_ + x] = palette_index(frame.at(x, y));
  }
  // The rectangle that differs from what is on screen (the whole frame at first).
  int x0 = 0, y0 = 0, x1 = width_ - 1, y1 = height_ - 1;
  std::vector<std::uint8_t>& canvas = impl_->canvas;
  if (frames_ > 0) {
    x0 = width_, y0 = height_, x1 = -1, y1 = -1;
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x)
        if (idx[static_cast<size_t>(y) * width_ + x] != canvas[static_cast<size_t>(y) * width_ + x])
          x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    if (x1 < 0) x0 = x1 = y0 = y1 = 0;  // nothing changed: one pixel, shown unchanged
  }
  const bool transparency = adaptive_ && frames_ > 0;
  GraphicsControlBlock gcb{};
  gcb.DisposalMode = DISPOSE_DO_NOT;
  gcb.UserInputFlag = false;
  gcb.DelayTime = delay_cs_;
  gcb.TransparentColor = transparency ? kTransparent : NO_TRANSPARENT_COLOR;
  GifByteType ext[4];
  EGifGCBToExtension(&gcb, ext);
  if (EGifPutExtension(gif, GRAPHICS_EXT_FUNC_CODE, 4, ext) == GIF_ERROR) impl_->fail("graphics control", gif->Error);
  const int rw = x1 - x0 + 1, rh = y1 - y0 + 1;
  if (EGifPutImageDesc(gif, x0, y0, rw, rh, false, nullptr) == GIF_ERROR) impl_->fail("image descriptor", gif->Error);
  std::vector<GifPixelType> line(rw);
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const size_t i = static_cast<size_t>(y) * width_ + x;
      line[x - x0] = transparency && idx[i] == canvas[i] ? kTransparent : idx[i];
    }
    if (EGifPutLine(gif, line.data(), rw) == GIF_ERROR) impl_->fail("pixel data", gif->Error);
  }
  if (frames_ == 0)
    canvas = idx;
  else
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) canvas[static_cast<size_t>(y) * width_ + x] = idx[static_cast<size_t>(y) * width_ + x];
  ++frames_;
}

void GifWriter::close() {
  finish();
  commit();
}

void GifWriter::commit() {
  if (!impl_ || impl_->gif != nullptr) throw std::logic_error("GifWriter: commit() before finish()");
  impl_->file.commit();
}

void GifWriter::finish() {
  if (!impl_ || impl_->gif == nullptr) throw std::logic_error("GifWriter: already closed");
  if (frames_ == 0) throw std::runtime_error("cannot write GIF " + impl_->file.path() + ": no frames");
  int err = 0;
  const int rc = EGifCloseFile(impl_->gif, &err);
  impl_->gif = nullptr;  // EGifCloseFile frees it even on error
  if (rc == GIF_ERROR) impl_->fail("closing", err);
}

#else  // !SUHMO_HAVE_GIFLIB

struct GifWriter::Impl {};

GifWriter::GifWriter(const std::string& path, int, int, int delay_cs, bool, GifColours)
    : width_(0), height_(0), delay_cs_(delay_cs) {
  throw std::runtime_error("cannot write GIF " + path + ": suhmo was built without giflib (SUHMO_WITH_MEDIA=OFF)");
}
GifWriter::~GifWriter() = default;
void GifWriter::add_frame(const Image&) { throw std::logic_error("GifWriter: built without giflib"); }
void GifWriter::close() { throw std::logic_error("GifWriter: built without giflib"); }
void GifWriter::finish() { throw std::logic_error("GifWriter: built without giflib"); }
void GifWriter::commit() { throw std::logic_error("GifWriter: built without giflib"); }

#endif

}  // namespace suhmo::media
