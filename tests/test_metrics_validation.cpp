// ValidationScorer (metrics/validation.hpp) with stand-in generators on the real data (train
// fits the suite, the test split plays the validation split): real motion from the reference is
// admitted and ranks first; a generator that never moves and one whose points random-walk are
// rejected, each for the reason the rule names.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "metrics/anchors.hpp"
#include "metrics/motion_stats.hpp"
#include "metrics/validation.hpp"
#include "tests/test_real_data.hpp"

using namespace suhmo;
using namespace suhmo::metrics;

namespace {

struct Fixture {
  std::vector<TrackMatrix> train, validation;
  ValidationScorer scorer;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    auto train = suhmo::testing::real_split("train");
    auto validation = suhmo::testing::real_split("test");
    ValidationScorer s(train, validation);
    return Fixture{std::move(train), std::move(validation), std::move(s)};
  }();
  return f;
}

// Frame u of a track reflected at both ends, for any integer u (any length stays real motion).
Eigen::RowVectorXd reflected(const TrackMatrix& track, Eigen::Index u) {
  const Eigen::Index n = track.rows(), period = 2 * (n - 1);
  u = ((u % period) + period) % period;
  if (u >= n) u = period - u;
  return track.row(u);
}

// Real frames from the reference on: sample 0 plays the track on, sample 1 backwards, samples 2
// and 3 the same but turning round after 20 frames. Every frame is a real frame of the reference's
// own track, and the samples differ as real motions do.
GenerateFn real_motion(const std::vector<TrackMatrix>& tracks) {
  return [&tracks](const Eigen::RowVectorXd& ref, int frames, int samples, std::uint64_t) {
    for (const TrackMatrix& tr : tracks)
      for (Eigen::Index t0 = 0; t0 < tr.rows(); ++t0) {
        if (tr.row(t0) != ref) continue;
        std::vector<TrackMatrix> out;
        for (int k = 0; k < samples; ++k) {
          const Eigen::Index dir = k % 2 == 0 ? 1 : -1;
          TrackMatrix s(frames + 1, kFrameDim);
          for (Eigen::Index t = 0; t <= frames; ++t) s.row(t) = reflected(tr, t0 + dir * (k >= 2 && t > 20 ? 40 - t : t));
          out.push_back(std::move(s));
        }
        return out;
      }
    throw std::runtime_error("reference not found in the validation tracks");
  };
}

GenerateFn still() {
  return [](const Eigen::RowVectorXd& ref, int frames, int samples, std::uint64_t) {
    return std::vector<TrackMatrix>(static_cast<std::size_t>(samples), static_anchor(ref, frames + 1));
  };
}

GenerateFn random_walk(double speed) {
  return [speed](const Eigen::RowVectorXd& ref, int frames, int samples, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<TrackMatrix> out;
    for (int k = 0; k < samples; ++k) out.push_back(noise_anchor(ref, frames + 1, speed, rng));
    return out;
  };
}

}  // namespace

TEST_CASE("validation scorer: real motion is admitted and beats static and random-walk generators", "[metrics][validation]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const Fixture& f = fixture();
  CHECK(f.scorer.references().size() == 24);
  CHECK(f.scorer.rare_references().size() == 3);
  const ValidationScore good = f.scorer.score(real_motion(f.validation));
  const ValidationScore bad_still = f.scorer.score(still());
  const ValidationScore bad_walk = f.scorer.score(random_walk(mean_speed(f.validation)));
  INFO("real:   " << ValidationScorer::csv_row(good));
  INFO("static: " << ValidationScorer::csv_row(bad_still));
  INFO("walk:   " << ValidationScorer::csv_row(bad_walk));
  CHECK(good.implausible_blocks.size() == 10);
  CHECK(good.admitted);
  CHECK(good.speed_ratio_40 == Approx(1.0).margin(0.2));
  CHECK(good.diversity_80 > 0.3);
  CHECK(good.max_block_implausible <= f.scorer.real_implausible() + 0.10);
  CHECK(f.scorer.real_implausible() >= 0.0);
  CHECK(f.scorer.real_implausible() < 0.3);

  CHECK_FALSE(bad_still.admitted);
  CHECK(bad_still.speed_ratio_40 == 0.0);
  CHECK(bad_still.static_share == 1.0);
  CHECK(bad_still.kmd40.value > 3 * good.kmd40.value);

  CHECK_FALSE(bad_walk.admitted);
  CHECK(bad_walk.max_block_implausible > 0.5);
  CHECK(bad_walk.rejected_because.find("implausible") != std::string::npos);

  CHECK(ValidationScorer::better(good, bad_still));
  CHECK(ValidationScorer::better(good, bad_walk));
  // Fast enough to run on every kept snapshot (the stand-ins cost nothing to generate). Wall
  // time on a shared CI machine varies several-fold, so this only guards against a gross slowdown.
  CHECK(good.seconds < 60.0);
  CHECK(ValidationScorer::csv_row(good).find(',') != std::string::npos);
}

TEST_CASE("validation scorer: the pace to meet is the training tracks', or the references' own", "[metrics][validation]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const Fixture& f = fixture();
  // The training tracks' pace does not depend on which validation tracks are given.
  const std::vector<TrackMatrix> fewer(f.validation.begin(), f.validation.begin() + static_cast<std::ptrdiff_t>(f.validation.size() / 2));
  const ValidationScorer other_people(f.train, fewer);
  CHECK(other_people.real_pace_40() == f.scorer.real_pace_40());
  CHECK(other_people.real_pace_80() == f.scorer.real_pace_80());
  // The references' own pace is that of their frames 1..40 and 41..80.
  ValidationOptions own;
  own.speed_against_train = false;
  const ValidationScorer by_references(f.train, f.validation, own);
  std::vector<TrackMatrix> real_1_40;
  for (const TrackMatrix& w : by_references.references()) real_1_40.emplace_back(w.middleRows(1, 40));
  CHECK(by_references.real_pace_40() == Approx(mean_speed(real_1_40)).epsilon(1e-12));
  CHECK(by_references.real_pace_40() != Approx(f.scorer.real_pace_40()).epsilon(1e-3));
  // The same generations, judged against either pace: only the denominator differs.
  const ValidationScore walk_train = f.scorer.score(random_walk(0.5 * mean_speed(f.validation)));
  const ValidationScore walk_own = by_references.score(random_walk(0.5 * mean_speed(f.validation)));
  CHECK(walk_train.speed_ratio_40 > 0.0);
  CHECK(walk_train.speed_ratio_40 * f.scorer.real_pace_40() == Approx(walk_own.speed_ratio_40 * by_references.real_pace_40()).epsilon(1e-12));
  CHECK(walk_train.speed_ratio_80 * f.scorer.real_pace_80() == Approx(walk_own.speed_ratio_80 * by_references.real_pace_80()).epsilon(1e-12));
  CHECK(walk_train.kmd40.value == walk_own.kmd40.value);
}

TEST_CASE("validation scorer: the rarest face of each track is scored apart", "[metrics][validation]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const Fixture& f = fixture();
  const ValidationOptions& o = f.scorer.options();
  const PlausibilityModel& plausibility = f.scorer.suite().plausibility();
  // Per track, the farthest frame that can start a whole window; the 3 farthest of those.
  std::vector<std::pair<double, Eigen::RowVectorXd>> farthest;
  for (const TrackMatrix& track : f.validation) {
    if (track.rows() <= o.horizon) continue;
    Eigen::Index at = 0;
    const double d = plausibility.distances(TrackMatrix(track.topRows(track.rows() - o.horizon))).maxCoeff(&at);
    farthest.emplace_back(d, track.row(at));
  }
  REQUIRE(farthest.size() >= 4);
  std::sort(farthest.begin(), farthest.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  const auto& rare = f.scorer.rare_references();
  REQUIRE(rare.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(rare[k].row(0) == farthest[k].second);
    CHECK(rare[k].rows() == o.horizon + 1);
  }
  CHECK(farthest[0].first > plausibility.threshold());  // a face the yardstick calls rare
  // People leave a rare face: their own continuations are mostly plausible.
  CHECK(f.scorer.rare_real_implausible() < 0.5);

  // A generator that holds every reference still: the evenly spread references start plausible,
  // so their blocks are clean; the rare faces' are not, and the rule does not look at them.
  const ValidationScore held = f.scorer.score(still());
  INFO(ValidationScorer::csv_row(held));
  CHECK(held.max_block_implausible == 0.0);
  CHECK(held.rare_implausible >= 1.0 / 3.0);
  ValidationScore unseen = held;
  unseen.rare_implausible = 0.0;
  f.scorer.apply_rule(unseen);
  CHECK(unseen.selection_score == held.selection_score);
  CHECK(unseen.rejected_because == held.rejected_because);

  // Real motion from the rare faces leaves them as the people did.
  const ValidationScore real = f.scorer.score(real_motion(f.validation));
  CHECK(real.rare_implausible < held.rare_implausible);

  ValidationOptions none = o;
  none.rare_references = 0;
  const ValidationScorer typical(f.train, f.validation, none);
  CHECK(typical.rare_references().empty());
  CHECK(typical.score(still()).rare_implausible == 0.0);
}

namespace {

// Every reference's mouth opens by the same amount over the first 40 frames and stays open: one
// expression for every face, with the samples of a reference alike.
GenerateFn one_expression() {
  return [](const Eigen::RowVectorXd& ref, int frames, int samples, std::uint64_t) {
    const double iod = (ref.segment<2>(2 * 45) - ref.segment<2>(2 * 36)).norm();
    TrackMatrix s = static_anchor(ref, frames + 1);
    for (Eigen::Index t = 1; t <= frames; ++t)
      for (int p : {6, 7, 8, 9, 10, 55, 56, 57, 58, 59, 65, 66, 67}) s(t, 2 * p + 1) += 0.3 * iod * std::min(1.0, t / 40.0);
    return std::vector<TrackMatrix>(static_cast<std::size_t>(samples), s);
  };
}

}  // namespace

TEST_CASE("validation scorer: collapse across references is about 1 when every face takes one expression", "[metrics][validation]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const Fixture& f = fixture();
  const ValidationScore collapsed = f.scorer.score(one_expression());
  const ValidationScore real = f.scorer.score(real_motion(f.validation));
  INFO("one expression: " << ValidationScorer::csv_row(collapsed));
  INFO("real:           " << ValidationScorer::csv_row(real));
  CHECK(collapsed.reference_collapse > 0.9);
  CHECK(real.reference_collapse < 0.5);
  // Reported, not ruled on: the same row without it is judged alike.
  ValidationScore unseen = collapsed;
  unseen.reference_collapse = 0.0;
  f.scorer.apply_rule(unseen);
  CHECK(unseen.admitted == collapsed.admitted);
  CHECK(unseen.selection_score == collapsed.selection_score);
  // Fewer than two drift references: no pair to compare.
  ValidationOptions one_drift;
  one_drift.drift_references = 1;
  const ValidationScorer single(f.train, f.validation, one_drift);
  CHECK(std::isnan(single.score(still()).reference_collapse));
}

TEST_CASE("validation scorer: the rule rejects by each criterion", "[metrics][validation]") {
  if (suhmo::testing::skip_without_real_landmarks()) return;
  const Fixture& f = fixture();
  ValidationScore s;
  s.kmd40.value = 2.0;
  s.max_block_implausible = 0.05, s.speed_ratio_40 = 1.0, s.speed_ratio_80 = 1.0, s.diversity_80 = 0.8;
  f.scorer.apply_rule(s);
  CHECK(s.admitted);
  CHECK(s.selection_score == 2.0);
  // The implausibility bar is the real continuations' share plus the margin.
  const double bar = f.scorer.real_implausible() + f.scorer.options().rule.implausible_margin;
  ValidationScore t = s;
  t.max_block_implausible = bar - 0.01;
  f.scorer.apply_rule(t);
  CHECK(t.admitted);
  t.max_block_implausible = bar + 0.01;
  f.scorer.apply_rule(t);
  CHECK_FALSE(t.admitted);
  CHECK(t.rejected_because.find("real continuations") != std::string::npos);
  CHECK(t.selection_score > 1e5);
  t = s, t.speed_ratio_80 = 0.5;
  f.scorer.apply_rule(t);
  CHECK(t.rejected_because.find("speed ratio at 80") != std::string::npos);
  t = s, t.diversity_80 = 0.01;
  f.scorer.apply_rule(t);
  CHECK(t.rejected_because.find("diversity") != std::string::npos);
}

TEST_CASE("validation scorer: bad options and too little validation data", "[metrics][validation]") {
  const std::vector<TrackMatrix> tiny{TrackMatrix::Random(50, kFrameDim)};
  ValidationOptions o;
  o.samples = 1;
  CHECK_THROWS_AS(ValidationScorer(tiny, tiny, o), std::invalid_argument);
  o = {};
  o.horizon = 40;
  CHECK_THROWS_AS(ValidationScorer(tiny, tiny, o), std::invalid_argument);
  CHECK_THROWS_AS(ValidationScorer(tiny, {}, {}), std::invalid_argument);
  o = {};
  o.rare_references = -1;
  CHECK_THROWS_AS(ValidationScorer(tiny, tiny, o), std::invalid_argument);
}
