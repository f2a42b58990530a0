// GIF writer: fixed-palette quantisation + giflib encoding (see gif.hpp). When the build has no
// giflib (SUHMO_HAVE_GIFLIB undefined: media support off), the writer throws on construction.
#include "media/gif.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "io/atomic_file.hpp"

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

#ifdef SUHMO_HAVE_GIFLIB

struct GifWriter::Impl {
  io::AtomicFile file;
  GifFileType* gif = nullptr;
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

GifWriter::GifWriter(const std::string& path, int width, int height, int delay_cs, bool loop)
    : impl_(std::make_unique<Impl>(path)), width_(width), height_(height), delay_cs_(delay_cs) {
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
  std::vector<GifColorType> colours(256);
  for (int i = 0; i < 256; ++i) colours[i] = {gif_palette()[i][0], gif_palette()[i][1], gif_palette()[i][2]};
  ColorMapObject* map = GifMakeMapObject(256, colours.data());
  if (map == nullptr) throw std::bad_alloc();
  EGifSetGifVersion(impl_->gif, true);  // GIF89a: needed for the extensions
  const int rc = EGifPutScreenDesc(impl_->gif, width, height, 8, 0, map);
  GifFreeMapObject(map);  // EGifPutScreenDesc keeps its own copy
  if (rc == GIF_ERROR) impl_->fail("screen descriptor", impl_->gif->Error);
  if (loop) {
    try {
      put_loop_extension(impl_->gif);
    } catch (const std::runtime_error& e) {
      impl_->fail(e.what(), impl_->gif->Error);
    }
  }
}

GifWriter::~GifWriter() = default;

void GifWriter::add_frame(const Image& frame) {
  if (!impl_ || impl_->gif == nullptr) throw std::logic_error("GifWriter: already closed");
  if (frame.width() != width_ || frame.height() != height_)
    throw std::invalid_argument("GifWriter: frame size differs from the GIF's");
  GraphicsControlBlock gcb{};
  gcb.DisposalMode = DISPOSE_DO_NOT;
  gcb.UserInputFlag = false;
  gcb.DelayTime = delay_cs_;
  gcb.TransparentColor = NO_TRANSPARENT_COLOR;
  GifByteType ext[4];
  EGifGCBToExtension(&gcb, ext);
  GifFileType* gif = impl_->gif;
  if (EGifPutExtension(gif, GRAPHICS_EXT_FUNC_CODE, 4, ext) == GIF_ERROR) impl_->fail("graphics control", gif->Error);
  if (EGifPutImageDesc(gif, 0, 0, width_, height_, false, nullptr) == GIF_ERROR)
    impl_->fail("image descriptor", gif->Error);
  std::vector<GifPixelType> line(width_);
  for (int y = 0; y < height_; ++y) {
    for (int x = 0; x < width_; ++x) line[x] = palette_index(frame.at(x, y));
    if (EGifPutLine(gif, line.data(), width_) == GIF_ERROR) impl_->fail("pixel data", gif->Error);
  }
  ++frames_;
}

void GifWriter::close() {
  if (!impl_ || impl_->gif == nullptr) throw std::logic_error("GifWriter: already closed");
  if (frames_ == 0) throw std::runtime_error("cannot write GIF " + impl_->file.path() + ": no frames");
  int err = 0;
  const int rc = EGifCloseFile(impl_->gif, &err);
  impl_->gif = nullptr;  // EGifCloseFile frees it even on error
  if (rc == GIF_ERROR) impl_->fail("closing", err);
  impl_->file.commit();
}

#else  // !SUHMO_HAVE_GIFLIB

struct GifWriter::Impl {};

GifWriter::GifWriter(const std::string& path, int, int, int delay_cs, bool) : width_(0), height_(0), delay_cs_(delay_cs) {
  throw std::runtime_error("cannot write GIF " + path + ": suhmo was built without giflib (SUHMO_WITH_MEDIA=OFF)");
}
GifWriter::~GifWriter() = default;
void GifWriter::add_frame(const Image&) { throw std::logic_error("GifWriter: built without giflib"); }
void GifWriter::close() { throw std::logic_error("GifWriter: built without giflib"); }

#endif

}  // namespace suhmo::media
