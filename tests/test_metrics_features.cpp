// Normalisation, PCA, motion features, motion maps, motion statistics and the suite on synthetic
// landmark sequences (the real-data anchors are in test_metrics_anchors.cpp).
#include <catch2/catch.hpp>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <functional>
#include <random>

#include "metrics/features.hpp"
#include "metrics/motion_map.hpp"
#include "metrics/motion_stats.hpp"
#include "metrics/pca.hpp"
#include "metrics/plausibility.hpp"
#include "metrics/suite.hpp"

using namespace suhmo;
using namespace suhmo::metrics;
using Catch::Detail::Approx;

namespace {

// A fixed face-like cloud of 68 points (radius ~ 50 px) around (200, 150).
TrackMatrix base_face() {
  TrackMatrix f(1, kFrameDim);
  for (int p = 0; p < kNumLandmarks; ++p) {
    const double a = 2 * M_PI * p / kNumLandmarks, r = 40 + 15 * std::sin(3.0 * p);
    f(0, 2 * p) = 200 + r * std::cos(a);
    f(0, 2 * p + 1) = 150 + r * std::sin(a);
  }
  return f;
}

// Head-like motion: smooth random translation, roll and scale plus small tracking jitter.
TrackMatrix synthetic_track(int frames, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> phase(0, 2 * M_PI);
  std::normal_distribution<double> jitter(0, 0.3);
  const double px = phase(rng), py = phase(rng), pr = phase(rng);
  const TrackMatrix face = base_face();
  TrackMatrix t(frames, kFrameDim);
  for (int k = 0; k < frames; ++k) {
    const double dx = 8 * std::sin(0.11 * k + px), dy = 5 * std::sin(0.07 * k + py), roll = 0.08 * std::sin(0.05 * k + pr);
    for (int p = 0; p < kNumLandmarks; ++p) {
      const double x = face(0, 2 * p) - 200, y = face(0, 2 * p + 1) - 150;
      t(k, 2 * p) = 200 + dx + std::cos(roll) * x - std::sin(roll) * y + jitter(rng);
      t(k, 2 * p + 1) = 150 + dy + std::sin(roll) * x + std::cos(roll) * y + jitter(rng);
    }
  }
  return t;
}

std::vector<TrackMatrix> synthetic_set(int tracks, int frames, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<TrackMatrix> out;
  for (int i = 0; i < tracks; ++i) out.push_back(synthetic_track(frames, rng));
  return out;
}

TrackMatrix translated(const TrackMatrix& seq, double vx, double vy) {
  TrackMatrix out = seq;
  for (Eigen::Index t = 0; t < out.rows(); ++t)
    for (int p = 0; p < kNumLandmarks; ++p) {
      out(t, 2 * p) += vx * t;
      out(t, 2 * p + 1) += vy * t;
    }
  return out;
}

}  // namespace

TEST_CASE("frame normalisation removes translation and scale only", "[metrics]") {
  const TrackMatrix f = base_face();
  const FrameGeometry g = frame_geometry(f.row(0));
  REQUIRE(g.centroid.x() == Approx(200).epsilon(1e-2));
  TrackMatrix moved = (f.array() * 2.5 + 7.0).matrix();
  REQUIRE(frame_geometry(moved.row(0)).rms_radius == Approx(2.5 * g.rms_radius));
  REQUIRE((normalize_frames(moved) - normalize_frames(f)).cwiseAbs().maxCoeff() < 1e-12);
  const TrackMatrix n = normalize_frames(f);
  REQUIRE(frame_geometry(n.row(0)).rms_radius == Approx(1.0));
  REQUIRE(frame_geometry(n.row(0)).centroid.norm() < 1e-12);
}

TEST_CASE("first-frame normalisation keeps motion inside the window", "[metrics]") {
  const TrackMatrix seq = translated(base_face().replicate(5, 1), 3.0, 0.0);
  const double s = frame_geometry(seq.row(0)).rms_radius;
  const TrackMatrix n = normalize_by_first_frame(seq);
  REQUIRE(n(4, 0) - n(0, 0) == Approx(12.0 / s));
  REQUIRE((normalize_frames(seq).row(4) - normalize_frames(seq).row(0)).norm() < 1e-12);
}

TEST_CASE("cut_windows and the motion window layout", "[metrics]") {
  const std::vector<TrackMatrix> seqs{base_face().replicate(45, 1), base_face().replicate(9, 1)};
  REQUIRE(cut_windows(seqs, 10, 5).size() == 8);  // starts 0, 5, ..., 35 of the first; none of the second
  const std::vector<TrackMatrix> two{base_face().replicate(12, 1), translated(base_face().replicate(25, 1), 3.0, 0.0)};
  const auto origins = window_origins(two, 10, 7);  // starts 0 of the first; 0, 7, 14 of the second
  const auto windows = cut_windows(two, 10, 7);
  REQUIRE(origins.size() == 4);
  REQUIRE(windows.size() == 4);
  REQUIRE(origins[0].sequence == 0);
  REQUIRE(origins[3].sequence == 1);
  REQUIRE(origins[3].start == 14);
  for (std::size_t i = 0; i < origins.size(); ++i)
    REQUIRE(windows[i] == two[origins[i].sequence].middleRows(origins[i].start, 10));
  const TrackMatrix seq = translated(base_face().replicate(10, 1), 1.0, -2.0);
  const double s = frame_geometry(seq.row(0)).rms_radius;
  const Eigen::MatrixXd f = motion_window_features({seq}, 10);
  REQUIRE(f.cols() == 2 * 9 * kFrameDim);
  REQUIRE(motion_feature_blocks(10) == std::vector<int>{9 * kFrameDim, 9 * kFrameDim});
  const Eigen::Index half = 9 * kFrameDim;
  REQUIRE(f(0, 0) == Approx(1.0 / s));                          // first velocity, x of point 0
  REQUIRE(f(0, half - 1) == Approx(-2.0 / s));                  // last velocity, y of point 67
  REQUIRE(f(0, 2 * half - 1) == Approx(-18.0 / s));             // last displacement, y of point 67
  REQUIRE_THROWS(motion_window_features({seq}, 8));
}

TEST_CASE("PCA recovers the principal axes, via covariance or Gram matrix", "[metrics]") {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> n;
  const Eigen::Vector4d sd(5, 3, 1, 0.1);
  Eigen::MatrixXd x(400, 4);
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    for (int j = 0; j < 4; ++j) x(i, j) = 10 + sd(j) * n(rng);
  const Pca p = Pca::fit(x, {2, 0});
  REQUIRE(p.components() == 2);
  const Eigen::RowVector4d mean = x.colwise().mean();
  const Eigen::RowVector4d e0(1, 0, 0, 0);
  REQUIRE(std::abs(p.project(mean + e0)(0, 0)) == Approx(1).margin(0.02));  // first axis = x0
  REQUIRE(p.project(mean).norm() < 1e-9);
  REQUIRE(p.eigenvalues()(0) == Approx(25).epsilon(0.15));
  REQUIRE(Pca::fit(x, {0, 0.99}).components() == 3);  // (25 + 9 + 1) / 35.01 > 0.99
  // N < d (5 samples, 12 dims): the Gram route must give the covariance route's spectrum.
  Eigen::MatrixXd few(5, 12);
  for (Eigen::Index i = 0; i < few.size(); ++i) few.data()[i] = n(rng);
  const Pca gram = Pca::fit(few, {3, 0});
  const Eigen::MatrixXd c = few.rowwise() - few.colwise().mean();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> direct(c.transpose() * c / 4.0);
  REQUIRE(gram.eigenvalues()(0) == Approx(direct.eigenvalues()(11)));
  REQUIRE(gram.eigenvalues()(2) == Approx(direct.eigenvalues()(9)));
  REQUIRE(Pca::fit(few, {0, 1.0}).components() == 4);  // 5 centred samples span 4 directions
  REQUIRE(gram.project(few).colwise().squaredNorm()(0) / 4.0 == Approx(gram.eigenvalues()(0)));
}

TEST_CASE("FeatureSpace equalises blocks and scales to unit mean variance", "[metrics]") {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n;
  Eigen::MatrixXd x(300, 6);
  for (Eigen::Index i = 0; i < x.rows(); ++i)
    for (int j = 0; j < 6; ++j) x(i, j) = (j < 3 ? 100.0 : 0.01) * n(rng);
  const FeatureSpace fs = FeatureSpace::fit(x, {3, 3}, 6);
  // Without the block weights the first 3 components would all be block 1 with ~1e8 times the variance.
  const Eigen::VectorXd ev = fs.pca().eigenvalues();
  REQUIRE(ev(0) / ev(5) < 2.0);
  const Eigen::MatrixXd e = fs.embed(x);
  REQUIRE(e.colwise().squaredNorm().mean() / 299.0 == Approx(1.0).epsilon(1e-9));
  REQUIRE_THROWS(FeatureSpace::fit(x, {3, 2}, 2));
}

TEST_CASE("motion maps: weights, mass, and sharp vs smeared", "[metrics]") {
  MotionMapOptions o;
  const TrackMatrix still = base_face().replicate(40, 1);
  const Eigen::MatrixXd m = motion_map(still, o);
  REQUIRE(m.rows() == 32);
  REQUIRE(m.sum() == Approx(68.0).epsilon(1e-5));
  const Eigen::MatrixXd moving = motion_map(translated(still, 1.5, 0.5), o);
  REQUIRE(moving.sum() == Approx(68.0).epsilon(1e-5));
  REQUIRE((moving.array() > 1e-6).count() > (m.array() > 1e-6).count());
  REQUIRE(moving.maxCoeff() < m.maxCoeff());
  // EMA with a 20-frame half-life: the first of 40 frames weighs 0.5^(39/20) of the last.
  const auto w = media::motion_weights(40, {media::MotionWeighting::kEma, std::exp2(-1.0 / o.ema_half_life), false});
  REQUIRE(w.front() / w.back() == Approx(std::pow(0.5, 39.0 / 20)));
  o.raster_resolution = 100;
  REQUIRE_THROWS(motion_map(still, o));
}

TEST_CASE("speeds, static share and motion spread", "[metrics]") {
  const TrackMatrix still = base_face().replicate(20, 1);
  const TrackMatrix moving = translated(still, 3.0, 4.0);  // 5 px per frame
  const double s = frame_geometry(still.row(0)).rms_radius;
  REQUIRE(sequence_speed(still) == 0.0);
  REQUIRE(sequence_speed(moving) == Approx(5.0 / s));
  REQUIRE(mean_speed({still, moving}) == Approx(2.5 / s));
  const double threshold = static_threshold({moving, moving, still}, 0.1);
  REQUIRE(threshold == Approx(0.5 / s));
  REQUIRE(static_share({still, moving, moving, still}, threshold) == Approx(0.5));
  // Two motions from one start: distance 0 at t = 0 growing by 5 px a frame, mean over 20 frames 9.5 * 5 px.
  REQUIRE(motion_spread({still, moving}) == Approx(47.5 / s));
  REQUIRE(motion_spread({moving, moving}) == Approx(0.0));
  const Diversity d = diversity({{still, moving}, {moving}}, {still, moving, moving});
  REQUIRE(d.generated == Approx(47.5 / s));
  REQUIRE(d.real == Approx(47.5 / 1.5 / s));  // pairs: (s,m) (s,m) (m,m)
  REQUIRE(d.ratio == Approx(1.5));
}

TEST_CASE("collapse across references: one shared expression scores 1, unrelated ones about 0", "[metrics]") {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0, 1);
  const TrackMatrix face = base_face();
  const Eigen::RowVectorXd mean_shape = align_shape(face.row(0), face.row(0));  // its centred unit form
  auto random_shape = [&](double size) {
    Eigen::RowVectorXd d(kFrameDim);
    for (int i = 0; i < kFrameDim; ++i) d[i] = size * n(rng);
    return d;
  };
  // 12 references (a face each: base plus its own identity), 3 sequences of 60 frames from each
  // that move from the reference to reference + offset, plus per-frame jitter and a head translation.
  auto groups_with = [&](const std::function<Eigen::RowVectorXd(int)>& offset_of) {
    std::vector<std::vector<TrackMatrix>> groups;
    for (int r = 0; r < 12; ++r) {
      const Eigen::RowVectorXd reference = face.row(0) + random_shape(2.0), offset = offset_of(r);
      std::vector<TrackMatrix> g;
      for (int s = 0; s < 3; ++s) {
        TrackMatrix seq(60, kFrameDim);
        seq.row(0) = reference;
        for (int t = 1; t < 60; ++t) {
          seq.row(t) = reference + std::min(1.0, t / 20.0) * offset + random_shape(0.2);
          for (int p = 0; p < kNumLandmarks; ++p) seq(t, 2 * p) += 0.5 * t;
        }
        g.push_back(seq);
      }
      groups.push_back(g);
    }
    return groups;
  };
  const Eigen::RowVectorXd shared = random_shape(3.0);
  const double alike = reference_collapse(groups_with([&](int) { return shared; }), mean_shape, 30, 60);
  const double unrelated = reference_collapse(groups_with([&](int) { return random_shape(3.0); }), mean_shape, 30, 60);
  INFO("shared offset " << alike << ", unrelated offsets " << unrelated);
  CHECK(alike > 0.95);
  CHECK(std::abs(unrelated) < 0.2);
  CHECK_THROWS_AS(reference_collapse({groups_with([&](int) { return shared; })[0]}, mean_shape, 30, 60), std::invalid_argument);
  CHECK_THROWS_AS(reference_collapse(groups_with([&](int) { return shared; }), mean_shape, 30, 61), std::invalid_argument);
}

TEST_CASE("suite on synthetic motion: same process low, static high", "[metrics]") {
  const auto train = synthetic_set(12, 200, 1);
  const auto test = synthetic_set(6, 200, 2);
  const auto same = synthetic_set(6, 200, 3);
  SuiteConfig cfg;
  cfg.fld_components = 8;
  cfg.window_components = 8;
  const MetricSuite suite = MetricSuite::fit(train, cfg);
  const auto windows = [](const std::vector<TrackMatrix>& s) { return cut_windows(s, 40, 20); };
  std::vector<TrackMatrix> still;
  for (const TrackMatrix& w : windows(same)) still.push_back(w.row(0).replicate(40, 1));
  const MetricReport ok = suite.evaluate(windows(test), windows(same));
  const MetricReport bad = suite.evaluate(windows(test), still);
  REQUIRE(ok.fmd.size() == 3);
  for (std::size_t i = 0; i < ok.fmd.size(); ++i) REQUIRE(bad.fmd[i].result.distance > 5 * ok.fmd[i].result.distance);
  REQUIRE(bad.tfmd.distance > 5 * ok.tfmd.distance);
  REQUIRE(ok.speed_ratio == Approx(1.0).epsilon(0.1));
  REQUIRE(bad.static_share == 1.0);
  REQUIRE(ok.static_share == 0.0);
  const auto drift = suite.fld_drift(test, same, 40, 200);
  REQUIRE(drift.size() == 5);
}
