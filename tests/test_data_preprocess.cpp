// Tests of geometry, normalisation, kinematics, smoothing, mirroring, augmentation and window
// sampling (data/preprocess.hpp).
#include <catch2/catch.hpp>

#include "data/preprocess.hpp"

using namespace suhmo;
using namespace suhmo::data;

namespace {

// A random "face" held for T frames, optionally drifting `drift` px per frame on both axes.
TrackMatrix random_track(int T, std::uint64_t seed, double drift = 0.0) {
  Rng rng(seed);
  Eigen::RowVectorXd face(kFrameDim);
  for (int k = 0; k < kFrameDim; ++k) face[k] = uniform(rng, 100, 300);
  TrackMatrix m(T, kFrameDim);
  for (int t = 0; t < T; ++t) m.row(t) = face.array() + drift * t;
  return m;
}

// A frame with the right eye (36-41) at image x 0.3 and the left eye (42-47) at 0.7.
TrackMatrix frontal_eyes() {
  TrackMatrix m = random_track(3, 7);
  m /= 400.0;
  for (int i = 36; i < 48; ++i) m.col(2 * i).setConstant(i < 42 ? 0.3 : 0.7);
  return m;
}

}  // namespace

TEST_CASE("preprocess: inter-ocular distance, face height, landmark speed", "[data]") {
  TrackMatrix m = TrackMatrix::Zero(2, kFrameDim);
  for (int i = 42; i < 48; ++i) m(0, 2 * i) = 60;  // eye centres 60 px apart
  m(0, 2 * 8 + 1) = 100;                           // chin 100 px below the rest
  CHECK(inter_ocular_distance(m.row(0)) == Approx(60));
  CHECK(face_height(m.row(0)) == Approx(100));
  m.row(1) = m.row(0);
  m.row(1)(Eigen::seq(0, kFrameDim - 1, 2)).array() += 3;  // every point moves 3 px right
  m.row(1)(Eigen::seq(1, kFrameDim - 1, 2)).array() += 4;  // and 4 px down: 5 px
  const Eigen::VectorXd speed = landmark_speed(m);
  REQUIRE(speed.size() == 1);
  CHECK(speed[0] == Approx(5));
}

TEST_CASE("preprocess: CONFER window normalisation fits the 1.1x bounding square and round-trips", "[data]") {
  const TrackMatrix px = random_track(30, 3, 2.0);
  const NormalisedWindow n = normalise(px);
  REQUIRE(n.maps.size() == 30);
  CHECK(n.maps.front().scale == n.maps.back().scale);
  const double lo = n.frames.minCoeff(), hi = n.frames.maxCoeff();
  CHECK(hi - lo == Approx(1 / 1.1));  // the larger axis spans the square minus the 10 % margin
  CHECK(0.5 * (lo + hi) > 0.0);
  CHECK(lo >= 0.045 - 1e-12);
  CHECK(hi <= 0.955 + 1e-12);
  CHECK(denormalise(n.frames, n.maps).isApprox(px, 1e-12));
  // Head translation is kept: the drift is still there after normalisation.
  CHECK(n.frames(29, 0) - n.frames(0, 0) == Approx(2.0 * 29 * n.maps[0].scale));
}

TEST_CASE("preprocess: per-frame centring removes translation and round-trips", "[data]") {
  const TrackMatrix px = random_track(20, 4, 3.0);
  const NormalisedWindow n = normalise(px, Normalisation::kPerFrameCentred);
  CHECK(n.frames.row(0).isApprox(n.frames.row(19), 1e-12));
  CHECK(landmark_mean(n.frames.row(7), 0, 67).isApprox(Eigen::Vector2d(0.5, 0.5)));
  CHECK(denormalise(n.frames, n.maps).isApprox(px, 1e-12));
  // A generated continuation longer than the window keeps the last frame's map.
  TrackMatrix longer(25, kFrameDim);
  longer << n.frames, n.frames.bottomRows(5);
  CHECK(denormalise(longer, n.maps).bottomRows(5).isApprox(px.bottomRows(1).replicate(5, 1), 1e-12));
}

TEST_CASE("preprocess: kinematics are backward differences with caller-given frame-0 values", "[data]") {
  TrackMatrix x(5, 2);
  for (int t = 0; t < 5; ++t) x(t, 0) = t * t, x(t, 1) = -t;
  const Eigen::RowVectorXd v0 = Eigen::RowVectorXd::Constant(2, 0.5);
  const TrackMatrix k = kinematics(x, v0);
  REQUIRE(k.rows() == 5);
  REQUIRE(k.cols() == 6);
  CHECK(k.leftCols(2) == x);
  for (int t = 1; t < 5; ++t) {
    CHECK(k(t, 2) == 2 * t - 1);  // x_t - x_{t-1} of t^2
    CHECK(k(t, 3) == -1);
  }
  CHECK(k(0, 2) == 0.5);
  CHECK(k(0, 4) == 0);          // a0 defaults to zero
  CHECK(k(1, 4) == 1 - 0.5);    // vel_1 - v0
  for (int t = 2; t < 5; ++t) CHECK(k(t, 4) == 2);
  CHECK(kinematics(x)(0, 2) == 0);
  CHECK_THROWS_AS(kinematics(x, Eigen::RowVectorXd::Zero(3)), std::invalid_argument);
}

TEST_CASE("preprocess: moving average of 2 frames", "[data]") {
  TrackMatrix x(3, 1);
  x << 0, 2, 8;
  const TrackMatrix y = moving_average(x, 2);
  REQUIRE(y.rows() == 2);
  CHECK(y(0, 0) == 1);
  CHECK(y(1, 0) == 5);
  CHECK(moving_average(x, 1) == x);
}

TEST_CASE("preprocess: the mirror permutation is an involution with the iBUG fixed points", "[data]") {
  const auto& p = mirror_permutation();
  for (int i = 0; i < kNumLandmarks; ++i) CHECK(p[p[i]] == i);
  for (int fixed : {8, 27, 28, 29, 30, 33, 51, 57, 62, 66}) CHECK(p[fixed] == fixed);
  CHECK(p[0] == 16);
  CHECK(p[17] == 26);
  CHECK(p[36] == 45);
  CHECK(p[40] == 47);
  CHECK(p[48] == 54);
  CHECK(p[55] == 59);
  CHECK(p[65] == 67);
  int moved = 0;
  for (int i = 0; i < kNumLandmarks; ++i) moved += p[i] != i;
  CHECK(moved == 58);
}

TEST_CASE("preprocess: mirroring twice is the identity and keeps the eyes anatomically labelled", "[data]") {
  const TrackMatrix face = frontal_eyes();
  TrackMatrix m = face;
  mirror(m, 0.5);
  CHECK_FALSE(m.isApprox(face));
  const auto eye_x = [&](int first) { return landmark_mean(m.row(0), first, first + 5).x(); };
  CHECK(eye_x(42) > eye_x(36));  // subject's left eye still on the image right
  CHECK(eye_x(36) == Approx(0.3));
  mirror(m, 0.5);
  CHECK(m.isApprox(face, 1e-15));
}

TEST_CASE("preprocess: augmentation keeps the window inside [0, 0.99] and is seeded", "[data]") {
  const TrackMatrix w = normalise(random_track(45, 5, 1.0)).frames;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    TrackMatrix a = w, b = w;
    Rng r1(seed), r2(seed);
    augment(a, r1);
    augment(b, r2);
    CHECK(a == b);
    CHECK(a.minCoeff() >= 0);
    CHECK(a.maxCoeff() <= 0.99);
  }
}

TEST_CASE("preprocess: window sampler is deterministic, weights starts, builds pairs", "[data]") {
  // Two static tracks of different shape: a normalised window tells which track it came from.
  std::vector<Track> tracks(2);
  tracks[0].frames = random_track(100, 1);
  tracks[1].frames = random_track(1000, 2);
  const TrackMatrix shape0 = normalise(tracks[0].frames.topRows(45)).frames;

  SamplerOptions opt;  // L = 45, smoothing 2: 46 raw frames, 55 + 955 starts
  WindowSampler sampler(tracks, opt);
  CHECK(sampler.window_length() == 45);
  CHECK(sampler.num_starts() == 55 + 955);
  Rng a(42), b(42);
  const auto batch = sampler.sample(8, a);
  REQUIRE(batch.size() == 8);
  CHECK(batch[0].rows() == 45);
  CHECK(batch[0].cols() == kFrameDim);
  const auto again = sampler.sample(8, b);
  for (int i = 0; i < 8; ++i) CHECK(batch[i] == again[i]);

  int from_short = 0;
  Rng rng(1);
  const auto many = sampler.sample(2000, rng);
  for (const TrackMatrix& w : many) from_short += w.isApprox(shape0);
  CHECK(from_short == Approx(2000 * 55.0 / 1010).margin(40));

  opt.pairs = PairMode::kSameTrack;
  const auto pairs = WindowSampler(tracks, opt).sample(40, rng);
  for (int k = 0; k < 20; ++k) CHECK(pairs[2 * k].isApprox(pairs[2 * k + 1]));

  CHECK_THROWS_AS(sampler.sample(3, rng), std::invalid_argument);
  opt.pred_len = 2000;
  CHECK_THROWS_AS(WindowSampler(tracks, opt), std::invalid_argument);
}
