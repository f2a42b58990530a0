// Tests of media image IO: PNG write/read (stb), the GIF writer (giflib), atomic outputs and
// time resampling.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "media/gif.hpp"
#include "media/image_io.hpp"
#include "media/resample.hpp"
#include "tests/read_gif.hpp"
#include "tests/temp_dir.hpp"

#ifdef SUHMO_HAVE_GIFLIB
#include <gif_lib.h>
#endif

using namespace suhmo;
using namespace suhmo::media;
namespace fs = std::filesystem;
using suhmo::test::temp_dir;

namespace {

std::string head_bytes(const fs::path& p, size_t n) {
  std::ifstream in(p, std::ios::binary);
  std::string s(n, '\0');
  in.read(s.data(), static_cast<std::streamsize>(n));
  s.resize(static_cast<size_t>(in.gcount()));
  return s;
}

Image test_pattern(int w, int h) {
  Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at(x, y) = {x / float(w - 1), y / float(h - 1), (x + y) % 2 ? 1.f : 0.f};
  return img;
}

bool leftover_temp_files(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp-") != std::string::npos) return true;
  return false;
}
}  // namespace

TEST_CASE("PNG files round-trip through stb", "[media]") {
  const fs::path dir = temp_dir("png");
  const Image img = test_pattern(37, 21);
  const fs::path p = dir / "pattern.png";
  write_png(p.string(), img);
  CHECK(head_bytes(p, 8) == std::string("\x89PNG\r\n\x1a\n", 8));
  const Image back = read_image(p.string());
  REQUIRE(back.width() == 37);
  REQUIRE(back.height() == 21);
  CHECK(back.to_rgb8() == img.to_rgb8());
  CHECK_FALSE(leftover_temp_files(dir));

  PlanarImage gray(1, 4, 6);
  gray.at(0, 1, 2) = 0.5f;
  write_png_gray((dir / "gray.png").string(), gray, 0, 2.f);
  const Image g = read_image((dir / "gray.png").string());
  CHECK(g.width() == 6);
  CHECK(g.at(2, 1).r == Approx(1.f));
  CHECK(g.at(0, 0).r == Approx(0.f));
  fs::remove_all(dir);
}

TEST_CASE("image IO errors name the file", "[media]") {
  const fs::path dir = temp_dir("errors");
  const std::string missing = (dir / "missing.png").string();
  CHECK_THROWS_WITH(read_image(missing), Catch::Contains("missing.png"));
  std::ofstream((dir / "junk.png").string()) << "not an image";
  CHECK_THROWS_WITH(read_image((dir / "junk.png").string()), Catch::Contains("junk.png"));
  CHECK_THROWS_WITH(write_png((dir / "no_such_dir" / "x.png").string(), test_pattern(4, 4)), Catch::Contains("x.png"));
  CHECK_FALSE(fs::exists(dir / "no_such_dir"));
  fs::remove_all(dir);
}

TEST_CASE("lower_extension picks the output format", "[media]") {
  CHECK(lower_extension("a/B.PNG") == ".png");
  CHECK(lower_extension("folder") == "");
}

TEST_CASE("the GIF palette holds the cube and greys", "[media]") {
  CHECK(palette_index(kBlack) == 0);
  const auto& pal = gif_palette();
  const auto white = pal[palette_index(kWhite)];
  CHECK((white[0] == 255 && white[1] == 255 && white[2] == 255));
  const auto grey = pal[palette_index({0.4f, 0.4f, 0.4f})];
  CHECK((grey[0] == 102 && grey[1] == 102 && grey[2] == 102));
  const auto red = pal[palette_index({1.f, 0.f, 0.f})];
  CHECK((red[0] == 255 && red[1] == 0 && red[2] == 0));
  CHECK(gif_delay_for_fps(25) == 4);
  CHECK(gif_delay_for_fps(100) == 2);
}

#ifdef SUHMO_HAVE_GIFLIB
TEST_CASE("animated GIFs are valid, loop, and keep their frames and delays", "[media]") {
  const fs::path dir = temp_dir("gif");
  const fs::path p = dir / "anim.gif";
  {
    GifWriter gif(p.string(), 24, 16, 4);
    for (int f = 0; f < 3; ++f) {
      Image img(24, 16, kWhite);
      img.at(f, f) = {1.f, 0.f, 0.f};
      gif.add_frame(img);
    }
    CHECK_THROWS(gif.add_frame(Image(10, 10)));
    gif.close();
  }
  CHECK(head_bytes(p, 6) == "GIF89a");
  CHECK(fs::file_size(p) > 100);
  CHECK_FALSE(leftover_temp_files(dir));

  int err = 0;
  GifFileType* g = DGifOpenFileName(p.string().c_str(), &err);
  REQUIRE(g != nullptr);
  REQUIRE(DGifSlurp(g) == GIF_OK);
  CHECK(g->SWidth == 24);
  CHECK(g->SHeight == 16);
  CHECK(g->ImageCount == 3);
  GraphicsControlBlock gcb;
  REQUIRE(DGifSavedExtensionToGCB(g, 1, &gcb) == GIF_OK);
  CHECK(gcb.DelayTime == 4);
  // giflib files extensions that precede an image under that image.
  bool netscape = false;
  const SavedImage& first = g->SavedImages[0];
  for (int i = 0; i < first.ExtensionBlockCount; ++i)
    if (first.ExtensionBlocks[i].Function == APPLICATION_EXT_FUNC_CODE && first.ExtensionBlocks[i].ByteCount == 11 &&
        std::string(reinterpret_cast<char*>(first.ExtensionBlocks[i].Bytes), 11) == "NETSCAPE2.0")
      netscape = true;
  CHECK(netscape);
  // After the first frame only the changed rectangle is stored: frame 2's covers (1, 1)-(2, 2).
  CHECK(g->SavedImages[2].ImageDesc.Left == 1);
  CHECK(g->SavedImages[2].ImageDesc.Width == 2);
  DGifCloseFile(g, &err);
  // As shown, frame 2 has its red pixel at (2, 2), white elsewhere (the fixed palette's exact colours).
  const std::vector<Image> shown = suhmo::testing::read_gif(p.string());
  REQUIRE(shown.size() == 3);
  CHECK((shown[2].at(2, 2).r == 1.f && shown[2].at(2, 2).g == 0.f && shown[2].at(2, 2).b == 0.f));
  CHECK((shown[2].at(1, 1).r == 1.f && shown[2].at(1, 1).g == 1.f && shown[2].at(1, 1).b == 1.f));
  CHECK((shown[2].at(0, 0).r == 1.f && shown[2].at(0, 0).g == 1.f && shown[2].at(0, 0).b == 1.f));

  {  // abandoned without close(): nothing under the final name
    GifWriter gif((dir / "abandoned.gif").string(), 8, 8);
    gif.add_frame(Image(8, 8));
  }
  CHECK_FALSE(fs::exists(dir / "abandoned.gif"));
  CHECK_FALSE(leftover_temp_files(dir));
  fs::remove_all(dir);
}
#endif

TEST_CASE("resampling to the native rate is the identity; 30 -> 25 fps interpolates", "[media]") {
  TrackMatrix native(7, 2);
  std::vector<double> t25, t30;
  for (int i = 0; i < 7; ++i) {
    native(i, 0) = i;
    native(i, 1) = 10.0 * i;
    t25.push_back(i / 25.0);
    t30.push_back(i / 30.0);
  }
  const TrackMatrix same = resample_to_fps(native, t25, 25);
  REQUIRE(same.rows() == 7);
  CHECK(same == native);
  // 7 frames at 30 fps span 0.2 s -> 6 frames at 25 fps (t = 0, 0.04, ..., 0.2).
  const TrackMatrix r = resample_to_fps(native, t30, 25);
  REQUIRE(r.rows() == 6);
  for (int k = 0; k < 6; ++k) CHECK(r(k, 0) == Approx(k * 30.0 / 25.0));
  CHECK(r(5, 1) == Approx(60.0));
  native(3, 0) = std::numeric_limits<double>::quiet_NaN();
  const TrackMatrix withnan = resample_to_fps(native, t30, 25);
  CHECK(std::isfinite(withnan(1, 0)));  // t = 0.04 s: native frames 1 and 2
  CHECK(std::isnan(withnan(2, 0)));     // t = 0.08 s: native frames 2 and 3
  CHECK(std::isnan(withnan(3, 0)));     // t = 0.12 s: native frames 3 and 4
  CHECK(std::isfinite(withnan(4, 0)));
  std::vector<double> bad = t25;
  bad[3] = bad[2];
  CHECK_THROWS_AS(resample_to_fps(native, bad, 25), std::invalid_argument);
}

TEST_CASE("short gaps are filled linearly, long ones left as NaN", "[media]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  TrackMatrix m(10, 1);
  m << 0, nan, nan, 3, 4, nan, nan, nan, nan, 9;
  CHECK(fill_short_gaps(m, 3) == 2);
  CHECK(m(1, 0) == Approx(1));
  CHECK(m(2, 0) == Approx(2));
  CHECK(std::isnan(m(6, 0)));
}
