// stb-backed image IO. This is the one translation unit that defines the stb implementations.
#include "media/image_io.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <vector>

#include "io/atomic_file.hpp"

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_IMPLEMENTATION
#define STBI_FAILURE_USERMSG
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wsign-compare"
#endif
#include <stb_image.h>
#include <stb_image_write.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace suhmo::media {

namespace {
void append_bytes(void* context, void* data, int size) {
  static_cast<std::string*>(context)->append(static_cast<const char*>(data), static_cast<std::size_t>(size));
}

// Encoded in memory and written with write_file_atomic, which checks every write: stbi_write_png
// ignores fwrite/fclose errors, so on a full disk it would report success for a truncated file.
void write_png_bytes(const std::string& path, const std::uint8_t* px, int w, int h, int comp) {
  if (w <= 0 || h <= 0) throw std::runtime_error("cannot write " + path + ": empty image");
  std::string png;
  if (stbi_write_png_to_func(append_bytes, &png, w, h, comp, px, w * comp) == 0)
    throw std::runtime_error("cannot write " + path + ": PNG encoding failed");
  io::write_file_atomic(path, png);
}
}  // namespace

void write_png(const std::string& path, const Image& img) {
  const std::vector<std::uint8_t> rgb = img.to_rgb8();
  write_png_bytes(path, rgb.data(), img.width(), img.height(), 3);
}

void write_png_gray(const std::string& path, const PlanarImage& img, int channel, float gain) {
  if (channel < 0 || channel >= img.channels) throw std::invalid_argument("write_png_gray: no such channel");
  std::vector<std::uint8_t> g(static_cast<size_t>(img.width) * img.height);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      g[static_cast<size_t>(y) * img.width + x] =
          static_cast<std::uint8_t>(std::clamp(img.at(channel, y, x) * gain, 0.f, 1.f) * 255.f + 0.5f);
  write_png_bytes(path, g.data(), img.width, img.height, 1);
}

Image read_image(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw std::runtime_error("cannot read image " + path + ": no such file");
  int w = 0, h = 0, comp = 0;
  std::unique_ptr<stbi_uc, void (*)(void*)> px(stbi_load(path.c_str(), &w, &h, &comp, 3), stbi_image_free);
  if (!px) throw std::runtime_error("cannot read image " + path + ": " + stbi_failure_reason());
  return Image::from_rgb8(px.get(), w, h);
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace suhmo::media
