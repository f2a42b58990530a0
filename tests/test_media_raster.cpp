// Tests of media/raster: anti-aliased lines, face drawing, viewports, the metrics' dot
// rasterisation and motion-map weighting.
#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>

#include "raster/raster.hpp"

using namespace suhmo;
using namespace suhmo::media;

namespace {
float ink(const Image& img, int x, int y) { return 1.f - img.at(x, y).r; }  // black on white

double total_coverage(const std::vector<float>& cov) { return std::accumulate(cov.begin(), cov.end(), 0.0); }

TrackMatrix still_face(int frames, double dx_per_frame = 0) {
  TrackMatrix m(frames, kFrameDim);
  for (int t = 0; t < frames; ++t)
    for (int i = 0; i < kNumLandmarks; ++i) {
      const double a = 2 * M_PI * i / kNumLandmarks;
      m(t, 2 * i) = 0.5 + 0.3 * std::cos(a) + dx_per_frame * t;
      m(t, 2 * i + 1) = 0.5 + 0.3 * std::sin(a);
    }
  return m;
}
}  // namespace

TEST_CASE("a horizontal 1-px line covers exactly its row", "[media]") {
  Image img(20, 10, kWhite);
  draw_line(img, {2, 4}, {17, 4}, kBlack, 1.0);
  for (int x = 2; x <= 17; ++x) {
    CHECK(ink(img, x, 4) == Approx(1.0f));
    CHECK(ink(img, x, 3) == Approx(0.0f).margin(1e-6));
    CHECK(ink(img, x, 5) == Approx(0.0f).margin(1e-6));
  }
  CHECK(ink(img, 0, 4) == Approx(0.0f).margin(1e-6));
  CHECK(ink(img, 19, 4) == Approx(0.0f).margin(1e-6));
}

TEST_CASE("a line between pixel rows is shared half and half", "[media]") {
  Image img(20, 10, kWhite);
  draw_line(img, {2, 4.5}, {17, 4.5}, kBlack, 1.0);
  CHECK(ink(img, 10, 4) == Approx(0.5f));
  CHECK(ink(img, 10, 5) == Approx(0.5f));
  CHECK(ink(img, 10, 3) == Approx(0.0f).margin(1e-6));
}

TEST_CASE("anti-aliased coverage integrates to about length x width", "[media]") {
  for (double width : {1.0, 2.0, 3.0}) {
    for (double angle : {0.0, 0.3, 0.7854, 1.2}) {
      const double len = 40;
      const Point2 a{50, 50}, b{50 + len * std::cos(angle), 50 + len * std::sin(angle)};
      const Point2 pts[2] = {a, b};
      const std::vector<float> cov = polyline_coverage(120, 120, pts, false, width);
      // Round caps add ~ pi (w/2)^2 on top of length x width.
      const double expected = len * width + M_PI * width * width / 4;
      INFO("width " << width << " angle " << angle);
      CHECK(total_coverage(cov) == Approx(expected).epsilon(0.08));
      for (float c : cov) CHECK((c >= 0 && c <= 1));
    }
  }
}

TEST_CASE("a polyline does not double its ink at joints", "[media]") {
  const Point2 pts[3] = {{5, 5}, {15, 5}, {15, 15}};
  const std::vector<float> cov = polyline_coverage(30, 30, pts, false, 2.0);
  for (float c : cov) CHECK(c <= 1.0f);
  const Point2 closed[4] = {{5, 5}, {15, 5}, {15, 15}, {5, 15}};
  const std::vector<float> sq = polyline_coverage(30, 30, closed, true, 1.0);
  CHECK(sq[5 * 30 + 5] == Approx(1.0f));   // the closing edge reaches back to the first point
  CHECK(sq[10 * 30 + 5] == Approx(1.0f));  // on the closing edge (5,15)-(5,5)
}

TEST_CASE("non-finite points break a polyline instead of drawing garbage", "[media]") {
  const Point2 pts[3] = {{5, 5}, {NAN, 5}, {15, 15}};
  const std::vector<float> cov = polyline_coverage(30, 30, pts, false, 1.0);
  CHECK(total_coverage(cov) == 0.0);
}

TEST_CASE("draw_face uses the authors' colours per part", "[media]") {
  const TrackMatrix face = still_face(1);
  Image img(128, 128, kBlack);
  const Viewport vp = fit_viewport(bounding_box({face.data(), static_cast<size_t>(face.size())}), 128, 128);
  draw_face(img, {face.data(), static_cast<size_t>(kFrameDim)}, vp);
  // Landmark 8 (jaw) is green, 40 (eye) red, 62 (inner lip) pink.
  auto at = [&](int i) { return img.at(static_cast<int>(std::lround(vp.px(face(0, 2 * i)))), static_cast<int>(std::lround(vp.py(face(0, 2 * i + 1))))); };
  CHECK(at(8).g > 0.3f);
  CHECK(at(8).r < 0.1f);
  CHECK(at(39).r > 0.5f);
  CHECK(at(39).g < 0.1f);
  CHECK(part_colour(kLandmarkGroups[8]).r == 1.f);  // inner lip pink
  CHECK(part_colour(kLandmarkGroups[3]).b == 1.f);  // nose blue
}

TEST_CASE("fit_viewport centres the box and keeps the aspect ratio", "[media]") {
  const Box box{10, 20, 110, 70};  // 100 x 50
  const Viewport vp = fit_viewport(box, 200, 200, 0.0);
  CHECK(vp.scale == Approx(2.0));
  CHECK(vp.px(60) == Approx(99.5));
  CHECK(vp.py(45) == Approx(99.5));
  CHECK(vp.px(10) == Approx(-0.5));
  const Viewport one = fit_viewport({5, 5, 5, 5}, 64, 64);
  CHECK(std::isfinite(one.scale));
  CHECK_FALSE(Box{}.valid());
}

TEST_CASE("the digit font draws glyphs and measures them", "[media]") {
  Image img(40, 12, kBlack);
  const int w = draw_text(img, 0, 0, "10", kWhite, 2);
  CHECK(w == 16);
  CHECK(text_width("10", 2) == 14);
  CHECK(img.at(2, 0).r == 1.f);  // top of the '1' (middle column)
  CHECK(img.at(0, 0).r == 0.f);
}

TEST_CASE("rasterise_regions follows the reference dot rule", "[media]") {
  std::vector<double> frame(kFrameDim, 0.5);
  frame[0] = 0.999, frame[1] = -0.2;  // landmark 0 (jaw): clamped to 0.99 -> col 221, row 0
  frame[2 * 30] = 0.1, frame[2 * 30 + 1] = 0.2;  // landmark 30 (nose) -> channel 1
  frame[2 * 60] = 0.25, frame[2 * 60 + 1] = 0.75;  // landmark 60 (mouth) -> channel 2
  const PlanarImage img = rasterise_regions(frame, 224);
  CHECK(img.channels == 3);
  CHECK(img.at(0, 0, 221) == 1.f);
  CHECK(img.at(1, 44, 22) == 1.f);  // int(0.2 * 224) = 44, int(0.1 * 224) = 22
  CHECK(img.at(2, 168, 56) == 1.f);
  CHECK(img.at(0, 112, 112) == 1.f);  // the other jaw points
  const double total = std::accumulate(img.data.begin(), img.data.end(), 0.0);
  CHECK(total == 6.0);  // values are 0/1, the rest coincide at (112, 112) per channel
  const PlanarImage gray = rasterise_gray(frame, 224);
  CHECK(gray.channels == 1);
  CHECK(gray.at(0, 0, 221) == 1.f);
}

TEST_CASE("motion weights: EMA and linear ramp both increase toward the last frame", "[media]") {
  MotionMapOptions ema, lin;
  lin.weighting = MotionWeighting::kLinear;
  const std::vector<double> we = motion_weights(40, ema), wl = motion_weights(40, lin);
  CHECK(std::accumulate(we.begin(), we.end(), 0.0) == Approx(1.0));
  CHECK(std::accumulate(wl.begin(), wl.end(), 0.0) == Approx(1.0));
  for (int k = 1; k < 40; ++k) {
    CHECK(we[k] > we[k - 1]);
    CHECK(wl[k] > wl[k - 1]);
  }
  CHECK(wl.front() == Approx(0.01));  // reference: linspace(0.2, 0.8, 40) / 20
  CHECK(wl.back() == Approx(0.04));
  CHECK(we[39 - 8] / we[39] == Approx(0.5));  // default EMA halves every 8 frames
  // The EMA concentrates on recent frames much more than the ramp.
  CHECK(we.back() > wl.back());
  CHECK(we.front() < wl.front());
}

TEST_CASE("a motion map sums weighted dots; brighter means more recent", "[media]") {
  const TrackMatrix moving = still_face(20, 0.01);
  for (MotionWeighting w : {MotionWeighting::kEma, MotionWeighting::kLinear}) {
    MotionMapOptions opt;
    opt.weighting = w;
    const PlanarImage map = motion_map(moving, 224, opt);
    const double total = std::accumulate(map.data.begin(), map.data.end(), 0.0);
    CHECK(total == Approx(68.0).epsilon(0.05));  // each frame's 68 dots, weights summing to 1
    // Landmark 0's dot in the last frame outweighs its dot in the first.
    const auto col = [&](int t) { return static_cast<int>(std::clamp(moving(t, 0), 0.0, 0.99) * 224); };
    const int row = static_cast<int>(moving(0, 1) * 224);
    CHECK(map.at(0, row, col(19)) > map.at(0, row, col(0)));
  }
  MotionMapOptions gray;
  gray.regions = false;
  CHECK(motion_map(moving, 64, gray).channels == 1);
  const PlanarImage still = motion_map(still_face(10), 64);
  CHECK(*std::max_element(still.data.begin(), still.data.end()) == Approx(1.0f));  // a still face: sharp map
}

TEST_CASE("render_motion_map is brightest at the last frame's drawing", "[media]") {
  const TrackMatrix moving = still_face(16, 0.02);
  const Viewport vp = fit_viewport({0, 0, 1.4, 1}, 128, 128);
  const Image img = render_motion_map(moving, vp, 128, 128);
  auto brightness = [&](int t) {
    const int x = static_cast<int>(std::lround(vp.px(moving(t, 16)))), y = static_cast<int>(std::lround(vp.py(moving(t, 17))));
    const Rgb c = img.at(x, y);
    return c.r + c.g + c.b;
  };
  CHECK(brightness(15) > brightness(8));
  CHECK(brightness(8) > brightness(0));
}
