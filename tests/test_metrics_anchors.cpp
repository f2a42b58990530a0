// Anchors on the real data (train fits the suite and supplies the anchors, test is the reference):
// each degradation must be caught by the metrics meant to catch it (see metrics/anchors.hpp).
// Computing all anchors takes ~90 s of CPU, so those cases are [slow] (scripts/test.sh --slow);
// one reduced check (static vs real on FMD_20 and t-FMD) and the transformations themselves run
// with the default suite. docs/metrics.md has the current table.
#include <catch2/catch.hpp>

#include <filesystem>
#include <iostream>
#include <random>

#include "data/dataset.hpp"
#include "metrics/anchors.hpp"
#include "tests/test_real_data.hpp"

using namespace suhmo;
using namespace suhmo::metrics;

namespace {

std::vector<TrackMatrix> split(const std::string& name) { return suhmo::testing::real_split(name); }

// Computed once for all [slow] cases of this file.
const std::vector<AnchorRow>& anchors() {
  static const std::vector<AnchorRow> rows = [] {
    auto r = compute_anchors(split("train"), split("test"));
    std::cout << format_anchors(r) << format_anchor_ratios(r);
    return r;
  }();
  return rows;
}

const AnchorRow& anchor(const std::string& name) {
  for (const AnchorRow& r : anchors())
    if (r.name == name) return r;
  throw std::runtime_error("no anchor " + name);
}

double fmd(const AnchorRow& r, int tau) {
  for (const FmdScore& f : r.report.fmd)
    if (f.tau == tau) return f.result.distance;
  throw std::runtime_error("no FMD_" + std::to_string(tau));
}

const std::vector<int> kTaus{10, 20, 40};

}  // namespace

TEST_CASE("anchors: static vs real on FMD_20 and t-FMD (reduced suite)", "[metrics]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  SuiteConfig cfg;
  cfg.fmd_taus = {20};
  const auto train = split("train");
  const MetricSuite suite = MetricSuite::fit(train, cfg);
  const auto test = cut_windows(split("test"), 40, 20);
  const auto real = cut_windows(train, 40, 40);
  std::vector<TrackMatrix> still;
  for (const TrackMatrix& w : real) still.push_back(static_anchor(w, 40));
  const MetricReport good = suite.evaluate(test, real);
  const MetricReport bad = suite.evaluate(test, still);
  CHECK(bad.fmd.at(0).result.distance > 3 * good.fmd.at(0).result.distance);
  CHECK(bad.tfmd.distance > 2 * good.tfmd.distance);
  CHECK(bad.static_share == 1.0);
  CHECK(good.static_share == 0.0);
}

TEST_CASE("anchors: real train vs real test scores best on the dynamics metrics", "[metrics][slow]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const AnchorRow& real = anchor("real");
  for (const char* name : {"static", "noise", "doubled"})
    for (int tau : kTaus) CHECK(fmd(anchor(name), tau) > 1.5 * fmd(real, tau));
  CHECK(real.report.speed_ratio > 0.8);
  CHECK(real.report.speed_ratio < 1.25);
  CHECK(real.report.static_share == 0.0);
  CHECK(real.report.real_static_share == 0.0);
  for (const FmdScore& f : real.report.fmd) CHECK(f.result.ridge_used == 0.0);
}

TEST_CASE("anchors: static is caught by FMD, t-FMD and the static share", "[metrics][slow]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const AnchorRow& real = anchor("real");
  const AnchorRow& still = anchor("static");
  for (int tau : kTaus) CHECK(fmd(still, tau) > 3 * fmd(real, tau));
  CHECK(still.report.tfmd.distance > 2 * real.report.tfmd.distance);
  CHECK(still.report.static_share == 1.0);
  CHECK(still.report.speed_ratio == 0.0);
}

TEST_CASE("anchors: noise velocities are caught by FMD and FLD drift", "[metrics][slow]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const AnchorRow& real = anchor("real");
  const AnchorRow& noise = anchor("noise");
  for (int tau : kTaus) CHECK(fmd(noise, tau) > 2 * fmd(real, tau));
  REQUIRE(noise.drift.size() == 10);
  REQUIRE(real.drift.size() == 10);
  CHECK(noise.drift.back().distance > 3 * noise.drift.front().distance);
  CHECK(noise.drift.back().distance > 3 * real.drift.back().distance);
  CHECK(noise.report.speed_ratio == Approx(1.0).epsilon(0.1));  // built at the real speed
}

TEST_CASE("anchors: doubled speed is caught by FMD and the speed ratio", "[metrics][slow]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const AnchorRow& real = anchor("real");
  const AnchorRow& doubled = anchor("doubled");
  CHECK(fmd(doubled, 10) > 3 * fmd(real, 10));
  for (int tau : kTaus) CHECK(fmd(doubled, tau) > 1.5 * fmd(real, tau));
  CHECK(doubled.report.speed_ratio > 1.4);
}

double kmd(const AnchorRow& r, int tau) {
  for (const KmdScore& k : r.report.kmd)
    if (k.tau == tau) return k.result.value;
  throw std::runtime_error("no KMD_" + std::to_string(tau));
}

// The ordering the metrics keep on the real test split (docs/metrics.md has every number).
// KMD_40 puts every degenerate motion anchor at 3x real or more (measured: doubled 3.8x, noise
// 4.1x, jittered 7.1x, slowed 28x, frozen 28x, static 256x). The drifting anchor changes the face
// shape, not the motion, so no motion metric ranks it (KMD_40 0.6x): the implausible share does.
// FMD_40 is the paper's analogue and keeps its weaker ordering (slowed and jittered fool it).
TEST_CASE("anchors: KMD_40 ranks every degenerate motion 3x above real; plausibility catches drift and noise",
          "[metrics][slow]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const AnchorRow& real = anchor("real");
  for (const char* name : {"static", "noise", "doubled", "slowed", "jittered", "frozen"}) {
    const double se = anchor(name).report.kmd.back().result.se;
    INFO(name << ": KMD_40 " << kmd(anchor(name), 40) << " +- " << se << " vs real " << kmd(real, 40));
    CHECK(kmd(anchor(name), 40) > 3 * kmd(real, 40));
    // Clear of the bar by two standard errors, except doubled (15.9 +- 3.0 against 12.5: one).
    CHECK(kmd(anchor(name), 40) - 3 * kmd(real, 40) > (std::string(name) == "doubled" ? 1 : 2) * se);
  }
  for (const char* name : {"static", "noise", "doubled"}) {
    INFO(name << ": FMD_40 " << fmd(anchor(name), 40) << " vs " << fmd(real, 40));
    CHECK(fmd(anchor(name), 40) > 1.5 * fmd(real, 40));
  }
  CHECK(kmd(anchor("reversed"), 40) < 2 * kmd(real, 40));  // real motion played backwards is still real-like
  CHECK(fmd(anchor("frozen"), 40) > fmd(real, 40));
  CHECK(anchor("slowed").report.speed_ratio < 0.6);
  CHECK(anchor("jittered").report.speed_ratio > 1.3);
  CHECK(anchor("frozen").report.static_share > 0.2);
  for (const char* name : {"drifting", "noise"}) {
    INFO(name << ": implausible " << anchor(name).report.implausible_share << " vs real " << real.report.implausible_share);
    CHECK(anchor(name).report.implausible_share > real.report.implausible_share + 0.05);
    CHECK(anchor(name).implausible_drift.back() > 0.5);
  }
  CHECK(real.report.implausible_share < 0.10);
  CHECK(real.implausible_drift.size() == 10);
}

TEST_CASE("anchors: slowed, jittered and frozen transformations", "[metrics][anchors]") {
  TrackMatrix ramp(5, kFrameDim);
  for (int t = 0; t < 5; ++t) ramp.row(t).setConstant(t);
  const TrackMatrix slow = slowed_anchor(ramp, 0.5);
  REQUIRE(slow.rows() == 9);
  for (int t = 0; t < 9; ++t) CHECK(slow(t, 3) == Approx(0.5 * t));
  const TrackMatrix frozen = frozen_anchor(ramp, 2);
  CHECK(frozen(4, 0) == 1.0);
  CHECK(frozen(1, 0) == 1.0);
  CHECK(frozen(0, 0) == 0.0);
}

TEST_CASE("anchors: reversed motion has exactly the real frames", "[metrics][slow]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  CHECK(anchor("reversed").report.fld.distance == Approx(anchor("real").report.fld.distance).epsilon(1e-9));
}

TEST_CASE("kernel motion space: form is amplitude-free, still windows are finite, train is standardised", "[metrics][anchors]") {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> z(0.0, 1.0);
  // Smooth random motions around a face-like frame (points on a circle).
  TrackMatrix base(1, kFrameDim);
  for (int p = 0; p < kNumLandmarks; ++p) base(0, 2 * p) = std::cos(p), base(0, 2 * p + 1) = std::sin(p);
  std::vector<TrackMatrix> train;
  for (int k = 0; k < 60; ++k) {
    TrackMatrix w = base.replicate(10, 1);
    const double vx = 0.01 * z(rng), vy = 0.01 * z(rng), s = 1 + 0.5 * std::abs(z(rng));
    for (int t = 0; t < 10; ++t)
      for (int p = 0; p < kNumLandmarks; ++p) {
        w(t, 2 * p) += s * t * vx + 0.001 * z(rng);
        w(t, 2 * p + 1) += s * t * vy + 0.001 * z(rng);
      }
    train.push_back(w);
  }
  const KernelMotionSpace space = KernelMotionSpace::fit(train, 10, 4);
  const Eigen::MatrixXd e = space.embed(train);
  REQUIRE(e.cols() == 6);
  CHECK(e.colwise().mean().cwiseAbs().maxCoeff() < 1e-9);
  for (Eigen::Index c = 0; c < e.cols(); ++c)
    CHECK((e.col(c).array() - e.col(c).mean()).square().sum() / (e.rows() - 1) == Approx(1.0).epsilon(1e-6));
  // Twice the motion: the same form (first 4 coordinates), a larger log speed.
  TrackMatrix faster = train[0];
  for (int t = 0; t < 10; ++t) faster.row(t) = train[0].row(0) + 2 * (train[0].row(t) - train[0].row(0));
  const Eigen::MatrixXd both = space.embed({train[0], faster});
  CHECK((both.row(0).head(4) - both.row(1).head(4)).norm() < 1e-9);
  CHECK(both(1, 4) > both(0, 4));
  const Eigen::MatrixXd still = space.embed({base.replicate(10, 1)});
  CHECK(still.allFinite());
  CHECK(still(0, 4) < e.col(4).minCoeff());
}
