// Face plausibility (metrics/plausibility.hpp): Procrustes alignment removes exactly the
// similarities, and on the real data the share is 5 % for real test frames (by construction)
// while faces that are no longer faces (mouth in the nose, stretched, random walk) score near 1.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "data/synth.hpp"
#include "metrics/anchors.hpp"
#include "metrics/motion_stats.hpp"
#include "metrics/plausibility.hpp"
#include "tests/test_real_data.hpp"

using namespace suhmo;
using namespace suhmo::metrics;

namespace {

struct Real {
  std::vector<TrackMatrix> train, test;
  PlausibilityModel model;
};

// Fitted once for the whole file (~1 s).
const Real& real() {
  static const Real r = [] {
    Real x;
    x.train = suhmo::testing::real_split("train");
    x.test = suhmo::testing::real_split("test");
    x.model = PlausibilityModel::fit(x.train);
    x.model.calibrate(x.test);
    return x;
  }();
  return r;
}

// Applies f to every frame of every test track.
template <class F>
std::vector<TrackMatrix> each_frame(const std::vector<TrackMatrix>& seqs, F f) {
  std::vector<TrackMatrix> out = seqs;
  for (TrackMatrix& s : out)
    for (Eigen::Index t = 0; t < s.rows(); ++t) f(s.row(t));
  return out;
}

Eigen::Vector2d centroid(const Eigen::Ref<const Eigen::RowVectorXd>& f, int first, int last) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (int i = first; i <= last; ++i) c += Eigen::Vector2d(f(2 * i), f(2 * i + 1));
  return c / (last - first + 1);
}

}  // namespace

TEST_CASE("plausibility: alignment removes translation, scale and rotation, not reflection", "[metrics][plausibility]") {
  data::SynthOptions o;
  o.clips = 2;
  o.frames = 50;
  const TrackMatrix face = data::synthesise(o).front().frames;
  const Eigen::RowVectorXd target = align_shape(face.row(0), align_shape(face.row(0), Eigen::RowVectorXd::Zero(kFrameDim)));
  Eigen::RowVectorXd moved = face.row(0);
  const double th = 0.4, s = 2.5;
  for (int i = 0; i < kNumLandmarks; ++i) {
    const double x = face(0, 2 * i), y = face(0, 2 * i + 1);
    moved(2 * i) = s * (std::cos(th) * x - std::sin(th) * y) + 30;
    moved(2 * i + 1) = s * (std::sin(th) * x + std::cos(th) * y) - 7;
  }
  const Eigen::RowVectorXd a = align_shape(face.row(0), target), b = align_shape(moved, target);
  CHECK((a - b).norm() < 1e-9);
  CHECK(a.squaredNorm() == Approx(kNumLandmarks));  // unit RMS radius
  // A mirror image without relabelling is not a similarity: it stays far.
  Eigen::RowVectorXd flipped = face.row(0);
  for (int i = 0; i < kNumLandmarks; ++i) flipped(2 * i) = -flipped(2 * i);
  CHECK((align_shape(flipped, target) - a).norm() > 0.1);
  // mirror_shape relabels, so mirroring twice is the identity.
  CHECK((mirror_shape(mirror_shape(face.row(0))) - face.row(0)).norm() < 1e-12);
}

TEST_CASE("plausibility: real test frames score 5 %, mirrored ones about the same", "[metrics][plausibility]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const Real& r = real();
  CHECK(r.model.bank_size() == 6000);
  CHECK(r.model.implausible_share(r.test) == Approx(0.05).margin(0.005));
  const auto mirrored = each_frame(r.test, [](auto row) {
    Eigen::RowVectorXd m = mirror_shape(row);
    row = m;
  });
  CHECK(r.model.implausible_share(mirrored) < 0.10);
  // Train frames mostly lie in or near the bank.
  CHECK(r.model.implausible_share(r.train) < 0.05);
}

TEST_CASE("plausibility: deformed faces score near 1", "[metrics][plausibility]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const Real& r = real();
  // The mouth (48-67) moved so that its centre sits on the lower nose (31-35).
  const auto mouth_in_nose = each_frame(r.test, [](auto row) {
    const Eigen::Vector2d shift = centroid(row, 31, 35) - centroid(row, 48, 67);
    for (int i = 48; i <= 67; ++i) row(2 * i) += shift.x(), row(2 * i + 1) += shift.y();
  });
  const double mouth = r.model.implausible_share(mouth_in_nose);
  const auto stretch = [&](int axis) {
    return r.model.implausible_share(each_frame(r.test, [axis](auto row) {
      const Eigen::Vector2d c = centroid(row, 0, 67);
      for (int i = 0; i < kNumLandmarks; ++i) row(2 * i + axis) = c(axis) + 1.5 * (row(2 * i + axis) - c(axis));
    }));
  };
  const double wide = stretch(0), tall = stretch(1);
  // Random walk of every point from the first frame of each test track at the real speed.
  std::mt19937_64 rng(3);
  const double speed = mean_speed(r.test);
  std::vector<TrackMatrix> walks;
  for (const TrackMatrix& t : r.test) walks.emplace_back(noise_anchor(t, 200, speed, rng).bottomRows(160));
  const double walk = r.model.implausible_share(walks);
  INFO("mouth in nose " << mouth << ", 1.5x wide " << wide << ", 1.5x tall " << tall << ", random walk " << walk);
  CHECK(mouth >= 0.9);
  CHECK(wide >= 0.9);
  CHECK(tall >= 0.9);
  CHECK(walk >= 0.9);
}

TEST_CASE("plausibility: block shares and an uncalibrated model", "[metrics][plausibility]") {
  data::SynthOptions o;
  o.clips = 3;
  o.frames = 120;
  std::vector<TrackMatrix> train;
  for (const Track& t : data::synthesise(o)) train.push_back(t.frames);
  PlausibilityOptions po;
  po.bank_frames = 200;
  PlausibilityModel m = PlausibilityModel::fit(train, po);
  CHECK_FALSE(m.calibrated());
  CHECK(m.implausible_share(train) == 0.0);  // infinite threshold
  m.calibrate(train);
  CHECK(m.calibrated());
  const auto blocks = m.block_shares(train, 40, 400);
  CHECK(blocks.size() == 3);
  for (double b : blocks) CHECK((b >= 0 && b <= 1));
  CHECK_THROWS_AS(PlausibilityModel::fit({}), std::invalid_argument);
}
