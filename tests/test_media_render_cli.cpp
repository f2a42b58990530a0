// End-to-end tests of `suhmo render`: outputs for each OUT kind, and clear failures (non-zero
// exit) for bad inputs and flags. Runs the built binary (SUHMO_BINARY) on generated .npy files.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "data/landmarks.hpp"
#include "data/npy.hpp"
#include "media/image_io.hpp"
#include "tests/temp_dir.hpp"

using namespace suhmo;
namespace fs = std::filesystem;
using suhmo::test::temp_dir;

namespace {

// Exit code of `suhmo <args>` (output discarded).
int run_suhmo(const std::string& args) {
  const std::string cmd = std::string(SUHMO_BINARY) + " " + args + " >/dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// S samples x T frames of a ring "face" around (cx, cy) px that drifts right.
std::vector<float> moving_faces(int samples, int frames, double cx = 40, double cy = 30) {
  std::vector<float> v;
  for (int s = 0; s < samples; ++s)
    for (int t = 0; t < frames; ++t)
      for (int i = 0; i < kNumLandmarks; ++i) {
        const double a = 2 * M_PI * i / kNumLandmarks;
        v.push_back(static_cast<float>(cx + 15 * std::cos(a) + 0.5 * t + 3 * s));
        v.push_back(static_cast<float>(cy + 18 * std::sin(a)));
      }
  return v;
}

size_t count_files(const fs::path& dir, const std::string& prefix) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string().rfind(prefix, 0) == 0;
  return n;
}

std::string head_bytes(const fs::path& p, size_t n) {
  std::ifstream in(p, std::ios::binary);
  std::string s(n, '\0');
  in.read(s.data(), static_cast<std::streamsize>(n));
  return s;
}
}  // namespace

TEST_CASE("suhmo render writes folders, contact sheets, GIFs and motion maps", "[media]") {
  const fs::path dir = temp_dir("ok");
  const std::string npy = (dir / "samples.npy").string();
  const std::vector<float> v = moving_faces(2, 12);
  data::write_npy(npy, {2, 12, 68, 2}, v.data());

  SECTION("folder: one PNG per frame") {
    REQUIRE(run_suhmo("render --input " + npy + " --out " + (dir / "frames").string() + " --size 48") == 0);
    CHECK(count_files(dir / "frames", "frame_") == 12);
    const media::Image f = media::read_image((dir / "frames" / "frame_00000.png").string());
    CHECK(f.width() == 96);  // two samples side by side
    CHECK(f.height() == 48);
  }
  SECTION("contact sheet: samples as rows, every k-th frame as columns") {
    REQUIRE(run_suhmo("render --input " + npy + " --out " + (dir / "sheet.png").string() + " --size 40") == 0);
    const media::Image s = media::read_image((dir / "sheet.png").string());
    CHECK(s.height() == 80);
    CHECK(s.width() == 6 * 40);  // 12 frames, at most 10 columns: every 2nd frame
  }
#ifdef SUHMO_HAVE_GIFLIB
  SECTION("GIF") {
    REQUIRE(run_suhmo("render --input " + npy + " --out " + (dir / "anim.gif").string() + " --size 32 --fps 20") == 0);
    CHECK(head_bytes(dir / "anim.gif", 6) == "GIF89a");
    CHECK(fs::file_size(dir / "anim.gif") > 200);
  }
#endif
  SECTION("motion maps, both weightings, and frame/sample selection") {
    REQUIRE(run_suhmo("render --input " + npy + " --motion-map --out " + (dir / "mm.png").string() + " --size 40") == 0);
    CHECK(media::read_image((dir / "mm.png").string()).width() == 80);
    REQUIRE(run_suhmo("render --input " + npy + " --motion-map --motion-map-weighting linear --out " + (dir / "mm").string()) == 0);
    CHECK(count_files(dir / "mm", "motion_map_") == 2);
    REQUIRE(run_suhmo("render --input " + npy + " --samples 1 --frames 2:5 --out " + (dir / "sel").string() + " --size 24") == 0);
    CHECK(count_files(dir / "sel", "frame_") == 3);
    CHECK(media::read_image((dir / "sel" / "frame_00000.png").string()).width() == 24);
  }
  SECTION("other layouts: [T,136], [68,2], and a background photo") {
    const std::vector<float> one = moving_faces(1, 3);
    data::write_npy((dir / "flat.npy").string(), {3, 136}, one.data());
    data::write_npy((dir / "face.npy").string(), {68, 2}, one.data());
    CHECK(run_suhmo("render --input " + (dir / "flat.npy").string() + " --out " + (dir / "flat").string() + " --size 32") == 0);
    CHECK(count_files(dir / "flat", "frame_") == 3);
    CHECK(run_suhmo("render --input " + (dir / "face.npy").string() + " --out " + (dir / "face.png").string() + " --size 32") == 0);
    media::write_png((dir / "photo.png").string(), media::Image(80, 60, {0.3f, 0.3f, 0.3f}));
    REQUIRE(run_suhmo("render --input " + (dir / "face.npy").string() + " --background " + (dir / "photo.png").string() +
                  " --out " + (dir / "overlay.png").string()) == 0);
    const media::Image o = media::read_image((dir / "overlay.png").string());
    CHECK(o.width() == 80);  // the photo's own size: coordinates are its pixels
    CHECK(o.height() == 60);
    CHECK(o.at(55, 30).g > 0.35f);  // landmark 0 (jaw, green) at (55, 30)
  }
  fs::remove_all(dir);
}

TEST_CASE("suhmo render rejects bad inputs and flags with non-zero exits", "[media]") {
  const fs::path dir = temp_dir("bad");
  const std::string npy = (dir / "ok.npy").string();
  const std::vector<float> v = moving_faces(1, 4);
  data::write_npy(npy, {4, 68, 2}, v.data());
  std::vector<float> bad_shape(15, 1.f);
  data::write_npy((dir / "shape.npy").string(), {5, 3}, bad_shape.data());
  std::vector<float> with_nan = v;
  with_nan[77] = std::numeric_limits<float>::quiet_NaN();
  data::write_npy((dir / "nan.npy").string(), {4, 68, 2}, with_nan.data());
  const std::string out = " --out " + (dir / "x.png").string();

  // Bad files: exit 1.
  CHECK(run_suhmo("render --input " + (dir / "missing.npy").string() + out) == 1);
  CHECK(run_suhmo("render --input " + (dir / "shape.npy").string() + out) == 1);
  CHECK(run_suhmo("render --input " + (dir / "nan.npy").string() + out) == 1);
  CHECK(run_suhmo("render --input " + npy + " --background " + (dir / "nophoto.png").string() + out) == 1);
  // Bad flags: exit 2.
  CHECK(run_suhmo("render --input " + npy) == 2);
  CHECK(run_suhmo("render" + out) == 2);
  CHECK(run_suhmo("render --input " + npy + " --out " + (dir / "x.jpg").string()) == 2);
  CHECK(run_suhmo("render --input " + npy + out + " --size 0") == 2);
  CHECK(run_suhmo("render --input " + npy + out + " --size abc") == 2);
  CHECK(run_suhmo("render --input " + npy + out + " --fps -1") == 2);
  CHECK(run_suhmo("render --input " + npy + out + " --frames 3:1") == 2);
  CHECK(run_suhmo("render --input " + npy + out + " --frames 2:9") == 2);
  CHECK(run_suhmo("render --input " + npy + out + " --frames x") == 2);
  CHECK(run_suhmo("render --input " + npy + out + " --samples 2") == 2);
  CHECK(run_suhmo("render --input " + npy + out + " --motion-map-weighting cubic --motion-map") == 2);
  CHECK(run_suhmo("render --input " + npy + " --motion-map --out " + (dir / "x.gif").string()) == 2);
  CHECK(run_suhmo("render --input " + npy + out + " --no-such-flag") == 2);
  CHECK(run_suhmo("render --input " + npy + out + " stray") == 2);
  CHECK_FALSE(fs::exists(dir / "x.png"));
  fs::remove_all(dir);
}
