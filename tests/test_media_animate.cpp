// Photo animation: the fixed-mesh face warp (media/animate.hpp) and `suhmo animate` end to end
// on a tiny trained model and the Obama still of ../shared/data/media (skipped when absent), plus
// the video outputs of `render` and `generate`.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "data/landmarks.hpp"
#include "data/npy.hpp"
#include "media/animate.hpp"
#include "media/gif.hpp"
#include "media/image_io.hpp"
#include "media/palette.hpp"
#include "tests/read_gif.hpp"
#include "tests/ring_face.hpp"
#include "tests/temp_dir.hpp"
#include "tests/test_real_data.hpp"

#ifdef SUHMO_HAVE_EXTRACT
#include "media/extract/video_decoder.hpp"
#endif

using namespace suhmo;
using suhmo::testing::ring_face;
namespace fs = std::filesystem;

namespace {

// A textured test photo: smooth colour gradients plus a checker, so displacements are visible.
media::Image test_photo(int w, int h) {
  media::Image img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float c = ((x / 6 + y / 6) % 2) ? 0.2f : 0.0f;
      img.at(x, y) = {static_cast<float>(x) / w * 0.8f + c, static_cast<float>(y) / h * 0.8f, 0.5f - c};
    }
  return img;
}


double max_abs_diff(const media::Image& a, const media::Image& b) {
  double m = 0;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x) {
      const media::Rgb p = a.at(x, y), q = b.at(x, y);
      m = std::max({m, std::abs(double(p.r - q.r)), std::abs(double(p.g - q.g)), std::abs(double(p.b - q.b))});
    }
  return m;
}

}  // namespace

TEST_CASE("FaceMeshWarp: identity, translation, folds", "[media]") {
  const media::Image photo = test_photo(80, 70);
  const std::vector<double> ref = ring_face(40, 35, 15);
  const media::FaceMeshWarp warp(photo, ref);
  REQUIRE(warp.reference_points().size() == 76);
  REQUIRE(!warp.triangles().empty());

  SECTION("the reference pose reproduces the photo") {
    CHECK(warp.folded_triangles(ref) == 0);
    CHECK(max_abs_diff(warp.warp(ref), photo) < 1e-5);
  }
  SECTION("a whole-pixel translation of the face shifts the face's pixels") {
    std::vector<double> moved = ref;
    for (int i = 0; i < kNumLandmarks; ++i) moved[2 * i] += 3;
    CHECK(warp.folded_triangles(moved) == 0);
    const media::Image out = warp.warp(moved);
    // Inside the face the texture moved right by 3 px; the photo's corners stay put.
    for (int y = 30; y <= 40; ++y)
      for (int x = 38; x <= 44; ++x) {
        CHECK(std::abs(out.at(x, y).r - photo.at(x - 3, y).r) < 1e-4);
        CHECK(std::abs(out.at(x, y).b - photo.at(x - 3, y).b) < 1e-4);
      }
    CHECK(std::abs(out.at(0, 0).g - photo.at(0, 0).g) < 1e-6);
    CHECK(std::abs(out.at(79, 69).g - photo.at(79, 69).g) < 1e-6);
  }
  SECTION("a landmark thrown across the face would fold triangles; the warp prevents it") {
    std::vector<double> folded = ref;
    folded[0] = 40 - 25;  // point 0 (right-hand side of the ring) to the far left
    CHECK(warp.folded_triangles(folded) > 0);
    media::FoldReport plain, prevented;
    const media::Image out = warp.warp(folded, false, &plain);
    CHECK(out.width() == 80);
    CHECK(out.height() == 70);
    CHECK(plain.folds == warp.folded_triangles(folded));
    warp.warp(folded, true, &prevented);
    CHECK(prevented.requested_folds == plain.folds);
    CHECK(prevented.folds == 0);
    CHECK(prevented.moved_points >= 1);
    CHECK(prevented.max_shift > 1);
  }
  SECTION("non-finite landmarks are refused") {
    std::vector<double> bad = ref;
    bad[5] = std::nan("");
    CHECK_THROWS(warp.warp(bad));
  }
}

TEST_CASE("PhotoAnimation: panels side by side, downscaled photos, fold count", "[media]") {
  const media::Image photo = test_photo(120, 100);
  const std::vector<double> ref = ring_face(60, 50, 20);
  std::vector<TrackMatrix> tracks;
  for (int s = 0; s < 2; ++s) {
    TrackMatrix m(5, kFrameDim);
    for (int t = 0; t < 5; ++t)
      for (int i = 0; i < kFrameDim; ++i) m(t, i) = ref[i] + (i % 2 == 0 ? (s + 1) * 0.8 * t : 0.0);
    tracks.push_back(m);
  }
  SECTION("full size") {
    media::PhotoAnimationOptions o;
    o.frame_counter = false;
    const media::PhotoAnimation anim(photo, ref, tracks, o);
    CHECK(anim.samples() == 2);
    CHECK(anim.frames() == 5);
    CHECK(anim.scale() == 1.0);
    const media::Image f0 = anim.frame(0);
    CHECK(f0.width() == 240);
    CHECK(f0.height() == 100);
    CHECK(std::abs(f0.at(60, 50).r - photo.at(60, 50).r) < 1e-5);  // frame 0 is the photo
    std::vector<media::FoldReport> folds;
    anim.frame(4, &folds);
    REQUIRE(folds.size() == 2);
    CHECK(folds[0].requested_folds == 0);
    CHECK(folds[1].folds == 0);
  }
  SECTION("--size caps the longer side") {
    media::PhotoAnimationOptions o;
    o.max_side = 60;
    const media::PhotoAnimation anim(photo, ref, tracks, o);
    CHECK(anim.scale() == Approx(0.5));
    CHECK(anim.panel_width() == 60);
    CHECK(anim.panel_height() == 50);
    CHECK(anim.frame(4).width() == 120);
  }
#ifdef SUHMO_HAVE_GIFLIB  // GIF output needs giflib (SUHMO_WITH_MEDIA)
  SECTION("a GIF of it") {
    const fs::path gif = suhmo::test::temp_dir("photo_anim") / "anim.gif";
    const media::PhotoAnimation anim(photo, ref, tracks);
    media::GifWriter w(gif.string(), anim.width(), anim.height());
    for (int t = 0; t < anim.frames(); ++t) w.add_frame(anim.frame(t));
    w.close();
    CHECK(w.frames() == 5);
    CHECK(w.adaptive());  // a textured photo, not a line drawing
    REQUIRE(fs::exists(gif));
    std::ifstream in(gif, std::ios::binary);
    std::string head(6, '\0');
    in.read(head.data(), 6);
    CHECK(head == "GIF89a");
    fs::remove(gif);
  }
#endif

  SECTION("tracks of different lengths are refused") {
    tracks[1] = TrackMatrix(tracks[1].topRows(3));
    CHECK_THROWS(media::PhotoAnimation(photo, ref, tracks));
  }
}

#ifdef SUHMO_HAVE_EXTRACT
namespace {

int run_suhmo(const std::string& args, const std::string& log = "/dev/null") {
  const std::string cmd = std::string(SUHMO_BINARY) + " " + args + " >" + log + " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), {}};
}

// A 3-iteration model on 4 synthetic clips, trained once per test process.
const fs::path& tiny_model_dir() {
  static const fs::path dir = [] {
    const fs::path d = suhmo::test::temp_dir("animate");
    const std::string data = (d / "data").string(), run = (d / "run").string();
    REQUIRE(run_suhmo("synth --out " + data + " --clips 4 --frames 120") == 0);
    REQUIRE(run_suhmo("train --data " + data + " --out " + run + " --iters 3 --hidden 16 --batch 4 --threads 1 --quiet",
                      (d / "train.log").string()) == 0);
    return d;
  }();
  return dir;
}

}  // namespace

TEST_CASE("suhmo animate: a photo to a GIF and a landmark track; clear failures", "[media][slow]") {
  const fs::path photo = fs::path(suhmo::testing::shared_media_dir()) / "styletalk_Obama_clip1_f0300.png";
  if (!fs::exists(photo)) {
    WARN("skipped: " << photo << " is absent");
    return;
  }
  const fs::path dir = tiny_model_dir();
  const std::string run = (dir / "run").string();

  SECTION("two samples side by side, track [2, 6, 68, 2]") {
    const fs::path gif = dir / "obama.gif", npy = dir / "obama.npy", log = dir / "animate.log";
    const int rc = run_suhmo("animate --image " + photo.string() + " --model " + run + " --frames 5 --samples 2 --seed 3 --out " +
                                 gif.string() + " --landmarks-out " + npy.string() + " --threads 1",
                             log.string());
    INFO(slurp(log));
    REQUIRE(rc == 0);
    REQUIRE(fs::exists(gif));
    std::ifstream in(gif, std::ios::binary);
    std::string head(10, '\0');
    in.read(head.data(), 10);
    CHECK(head.substr(0, 6) == "GIF89a");
    const int w = static_cast<unsigned char>(head[6]) | (static_cast<unsigned char>(head[7]) << 8);
    const int h = static_cast<unsigned char>(head[8]) | (static_cast<unsigned char>(head[9]) << 8);
    const media::Image still = media::read_image(photo.string());
    CHECK(w == 2 * still.width());
    CHECK(h == still.height());
    const data::NpyArray track = data::read_npy(npy.string());
    CHECK(track.shape == std::vector<std::size_t>{2, 6, 68, 2});
    // Frame 0 is the photo's own landmarks: the fixture extracted with the same dlib model.
    const data::NpyArray fixture = data::read_npy((fs::path(suhmo::testing::shared_media_dir()) / "styletalk_Obama_clip1_f0300.npy").string());
    REQUIRE(fixture.data.size() >= 136);
    double err = 0;
    for (int i = 0; i < 136; ++i) err = std::max(err, std::abs(track.data[i] - fixture.data[i]));
    CHECK(err < 0.01);
    // No temp files left behind.
    for (const auto& e : fs::directory_iterator(dir)) CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
  }
  SECTION("no face: non-zero exit, nothing written") {
    const fs::path blank = dir / "blank.png", gif = dir / "blank.gif";
    media::write_png(blank.string(), media::Image(96, 96, media::Rgb{0.5f, 0.6f, 0.7f}));
    CHECK(run_suhmo("animate --image " + blank.string() + " --model " + run + " --frames 3 --out " + gif.string()) == 1);
    CHECK(!fs::exists(gif));
  }
  SECTION("unreadable photo, missing run dir, bad flags") {
    const fs::path junk = dir / "junk.png";
    std::ofstream(junk) << "not an image";
    const std::string gif = (dir / "x.gif").string();
    CHECK(run_suhmo("animate --image " + junk.string() + " --model " + run + " --frames 3 --out " + gif) == 1);
    CHECK(run_suhmo("animate --image " + (dir / "absent.png").string() + " --model " + run + " --frames 3 --out " + gif) == 1);
    CHECK(run_suhmo("animate --image " + photo.string() + " --model " + (dir / "no-such-run").string() + " --frames 3 --out " + gif) == 1);
    CHECK(run_suhmo("animate --image " + photo.string() + " --model " + run + " --frames 3 --out " + (dir / "x.txt").string()) == 2);
    CHECK(run_suhmo("animate --image " + photo.string() + " --model " + run + " --frames 0 --out " + gif) == 2);
    CHECK(!fs::exists(gif));
  }
}

TEST_CASE("suhmo render to .mp4; unknown extensions refused", "[media][video]") {
  const fs::path dir = suhmo::test::temp_dir("render_video");
  TrackMatrix m(12, kFrameDim);
  const std::vector<double> f = ring_face(100, 100, 30);
  for (int t = 0; t < 12; ++t)
    for (int i = 0; i < kFrameDim; ++i) m(t, i) = f[i] + (i % 2 ? 0.0 : t);
  std::vector<float> buf;
  for (int t = 0; t < 12; ++t)
    for (int i = 0; i < kFrameDim; ++i) buf.push_back(static_cast<float>(m(t, i)));
  const std::string npy = (dir / "t.npy").string();
  data::write_npy(npy, {12, 68, 2}, buf.data());
  const fs::path mp4 = dir / "t.mp4", log = dir / "log";
  const int rc = run_suhmo("render --input " + npy + " --out " + mp4.string() + " --size 64", log.string());
  INFO(slurp(log));
  REQUIRE(rc == 0);
  media::VideoDecoder d(mp4.string());
  CHECK(d.width() == 64);
  media::GrayFrame g;
  int n = 0;
  while (d.next(g)) ++n;
  CHECK(n == 12);
  CHECK(run_suhmo("render --input " + npy + " --out " + (dir / "t.avi").string(), log.string()) == 2);
  CHECK(slurp(log).find("t.avi") != std::string::npos);
}

TEST_CASE("suhmo animate: a GIF that looks like the photo, video, --compare, --json folds, bad photos", "[media][slow]") {
  const fs::path photo = fs::path(suhmo::testing::shared_media_dir()) / "styletalk_Obama_clip1_f0300.png";
  if (!fs::exists(photo)) {
    WARN("skipped: " << photo << " is absent");
    return;
  }
  const fs::path dir = suhmo::test::temp_dir("animate_out");
  const std::string run = (tiny_model_dir() / "run").string();
  const media::Image still = media::read_image(photo.string());
  const fs::path log = dir / "log";
  const std::string base = "animate --image " + photo.string() + " --model " + run + " --threads 1 --frames 8 ";

  SECTION("GIF frame 0 against the photo, fold statistics") {
    const fs::path gif = dir / "a.gif", json = dir / "a.json";
    const int rc = run_suhmo(base + "--out " + gif.string() + " --json " + json.string(), log.string());
    INFO(slurp(log));
    REQUIRE(rc == 0);
    const std::vector<media::Image> frames = suhmo::testing::read_gif(gif.string());
    REQUIRE(frames.size() == 9);
    REQUIRE(frames[0].width() == still.width());
    // The frame counter (top-left box) is masked: compared as the photo there.
    media::Image f0 = frames[0];
    for (int y = 0; y < 24; ++y)
      for (int x = 0; x < 60; ++x) f0.at(x, y) = still.at(x, y);
    const double psnr = media::psnr_db(still, f0);
    WARN("animate GIF frame 0: " << psnr << " dB PSNR against the photo");
    CHECK(psnr >= 35);
    const std::string stats = slurp(json);
    CHECK(stats.find("\"max_folds\": 0") != std::string::npos);
    CHECK(stats.find("\"per_frame\"") != std::string::npos);
    CHECK(stats.find("adaptive palette") != std::string::npos);
  }
  SECTION(".mp4 with --compare --draw-landmarks: still panel + animated panel") {
    const fs::path mp4 = dir / "a.mp4";
    const int rc = run_suhmo(base + "--out " + mp4.string() + " --compare --draw-landmarks", log.string());
    INFO(slurp(log));
    REQUIRE(rc == 0);
    media::VideoDecoder d(mp4.string());
    CHECK(d.width() == 2 * still.width());
    CHECK(d.height() == still.height());
    media::GrayFrame g;
    int n = 0;
    while (d.next(g)) ++n;
    CHECK(n == 9);
  }
  SECTION("bad input: one-line error naming the file, nothing written") {
    const fs::path out = dir / "bad.gif";
    CHECK(run_suhmo(base + "--out " + (dir / "x.avi").string(), log.string()) == 2);
    CHECK(slurp(log).find("x.avi") != std::string::npos);
    // Two faces: the photo twice, side by side.
    media::Image two(2 * still.width(), still.height());
    two.blit(still, 0, 0);
    two.blit(still, still.width(), 0);
    const fs::path twice = dir / "twice.png";
    media::write_png(twice.string(), two);
    CHECK(run_suhmo("animate --image " + twice.string() + " --model " + run + " --frames 3 --out " + out.string(), log.string()) == 1);
    CHECK(slurp(log).find("2 faces") != std::string::npos);
    CHECK(slurp(log).find(twice.string()) != std::string::npos);
    // Over the GIF size limit (16 panels of 256 x 256, 301 frames).
    CHECK(run_suhmo("animate --image " + photo.string() + " --model " + run + " --frames 300 --size 0 --samples 16 --out " +
                        out.string(),
                    log.string()) != 0);
    CHECK(!fs::exists(out));
  }
}
TEST_CASE("suhmo generate --video: the drawing as H.264, checked before generating", "[media][video]") {
  const fs::path dir = suhmo::test::temp_dir("generate_video");
  const std::string run = (tiny_model_dir() / "run").string();
  const std::vector<double> f = ring_face(100, 100, 30);
  std::vector<float> pose(f.begin(), f.end());
  const std::string ref = (dir / "ref.npy").string();
  data::write_npy(ref, {68, 2}, pose.data());
  const fs::path log = dir / "log", mp4 = dir / "g.mp4";
  const std::string base = "generate --model " + run + " --reference " + ref + " --frames 9 --samples 2 --threads 1 --out " +
                           (dir / "g.npy").string();
  const int rc = run_suhmo(base + " --video " + mp4.string() + " --gif-size 64", log.string());
  INFO(slurp(log));
  REQUIRE(rc == 0);
  media::VideoDecoder d(mp4.string());
  CHECK(d.width() == 128);
  CHECK(d.height() == 64);
  media::GrayFrame g;
  int n = 0;
  while (d.next(g)) ++n;
  CHECK(n == 10);
  fs::remove(dir / "g.npy");
  CHECK(run_suhmo(base + " --video " + (dir / "g.gif").string(), log.string()) == 2);
  CHECK(slurp(log).find("g.gif") != std::string::npos);
  CHECK(!fs::exists(dir / "g.npy"));  // refused before generating
}
#endif
