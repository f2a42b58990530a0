// The evaluation protocol in-process (metrics/evaluation.hpp), with stand-in generators on
// synthetic tracks: an oracle that replays the real continuation of each test window scores ~0 on
// every Fréchet metric (and, its samples being identical, 0 diversity); a generator that never
// moves is caught by FMD and the static share and equals the static-reference anchor; counts
// follow the protocol (one reference per test window, as many generated as real sequences).
#include <catch2/catch.hpp>

#include <map>

#include "data/synth.hpp"
#include "metrics/evaluation.hpp"

using namespace suhmo;
using namespace suhmo::metrics;

namespace {

struct Data {
  std::vector<TrackMatrix> train, test;
};

const Data& fixture_data() {
  static const Data d = [] {
    data::SynthOptions o;
    o.clips = 6;
    o.frames = 200;
    o.test_clips = 2;
    o.seed = 5;
    Data x;
    for (const Track& t : data::synthesise(o)) (t.split == "test" ? x.test : x.train).push_back(t.frames);
    return x;
  }();
  return d;
}

const MetricSuite& suite() {
  static const MetricSuite s = MetricSuite::fit(fixture_data().train);
  return s;
}

EvalOptions small_options() {
  EvalOptions o;
  o.horizons = {40, 80};
  o.samples = 2;
  o.max_references = 0;
  o.drift_references = 2;
  o.drift_frames = 120;
  o.anchors = false;
  return o;
}

double fmd(const MetricReport& r, int tau) {
  for (const FmdScore& f : r.fmd)
    if (f.tau == tau) return f.result.distance;
  return -1;
}

}  // namespace

TEST_CASE("eval protocol: an oracle replaying the real continuation scores ~0", "[eval]") {
  // Map each reference frame back to its window so the "generator" can replay the real frames.
  EvalOptions o = small_options();
  o.stride = 40;
  const auto windows = cut_windows(fixture_data().test, 81, o.stride);
  std::map<std::pair<double, double>, TrackMatrix> by_first;
  for (const TrackMatrix& w : windows) by_first[{w(0, 0), w(0, 1)}] = w;
  long calls = 0;
  GenerateFn oracle = [&](const Eigen::RowVectorXd& ref, int frames, int samples, std::uint64_t) {
    ++calls;
    const TrackMatrix& w = by_first.at({ref[0], ref[1]});
    TrackMatrix seq = TrackMatrix::Zero(frames + 1, kFrameDim);
    const Eigen::Index real = std::min<Eigen::Index>(w.rows(), frames + 1);
    seq.topRows(real) = w.topRows(real);
    for (Eigen::Index t = real; t <= frames; ++t) seq.row(t) = w.row(w.rows() - 1);  // drift tail: hold
    return std::vector<TrackMatrix>(static_cast<std::size_t>(samples), seq);
  };
  const EvalResult r = evaluate_generator(suite(), fixture_data().train, fixture_data().test, o, oracle);
  CHECK(r.references == static_cast<long>(windows.size()));
  CHECK(calls == r.references);
  REQUIRE(r.horizons.size() == 2);
  for (const HorizonResult& h : r.horizons) {
    INFO("horizon " << h.frames);
    CHECK(h.windows == r.references);
    CHECK(h.report.fld.distance < 1e-6);
    for (int tau : {10, 20, 40}) CHECK(fmd(h.report, tau) < 1e-6);
    CHECK(h.report.tfmd.distance < 1e-6);
    CHECK(h.report.speed_ratio == Approx(1.0));
    REQUIRE(h.diversity.has_value());
    CHECK(h.diversity->generated == Approx(0.0).margin(1e-12));  // identical samples
    REQUIRE(h.anchors.size() == 3);
    CHECK(h.anchors[1].name == "static-reference");
    CHECK(h.anchors[2].name == "slowed-train");
    CHECK(h.anchors[2].report.speed_ratio < h.anchors[0].report.speed_ratio);
    // Every sample of every reference enters KMD (2 samples here), the paired sample 0 the FMD.
    REQUIRE(h.report.kmd.size() == 3);
    CHECK(h.report.kmd.back().tau == 40);
    CHECK(h.report.kmd.back().result.n == 2 * h.windows);
    CHECK(h.anchors[0].report.kmd.back().result.n == 2 * h.windows);
    CHECK(fmd(h.anchors[1].report, 40) > 1.0);
  }
  CHECK(r.drift.size() == 3);
  CHECK(r.drift_references == 2);
}

TEST_CASE("eval protocol: a generator that never moves is caught", "[eval]") {
  EvalOptions o = small_options();
  o.max_references = 8;
  GenerateFn still = [](const Eigen::RowVectorXd& ref, int frames, int samples, std::uint64_t) {
    return std::vector<TrackMatrix>(static_cast<std::size_t>(samples), TrackMatrix(ref.replicate(frames + 1, 1)));
  };
  const EvalResult r = evaluate_generator(suite(), fixture_data().train, fixture_data().test, o, still);
  CHECK(r.references == 8);
  for (const HorizonResult& h : r.horizons) {
    CHECK(h.report.static_share == 1.0);
    CHECK(h.report.speed_ratio == 0.0);
    // It is exactly the static-reference protocol anchor.
    CHECK(fmd(h.report, 40) == Approx(fmd(h.anchors[1].report, 40)));
    CHECK(fmd(h.report, 40) > fmd(h.anchors[0].report, 40));
  }
}

TEST_CASE("eval protocol: options are validated", "[eval]") {
  EvalOptions o = small_options();
  o.horizons = {39};
  CHECK_THROWS_AS(validate(o), std::invalid_argument);
  o.horizons = {40, 40};
  CHECK_THROWS_AS(validate(o), std::invalid_argument);
  o = small_options();
  o.samples = 0;
  CHECK_THROWS_AS(validate(o), std::invalid_argument);
  o = small_options();
  o.drift_frames = 10;
  CHECK_THROWS_AS(validate(o), std::invalid_argument);
  CHECK(spread_indices(10, 3) == std::vector<std::size_t>{0, 3, 6});
  CHECK(spread_indices(2, 5) == std::vector<std::size_t>{0, 1});
  // Too few test windows for the horizon is a clear error, not an empty report.
  CHECK_THROWS_AS(reference_windows(fixture_data().test, 100000, 20, 0), std::runtime_error);
}

TEST_CASE("eval protocol: the drift is traced to the references that make it", "[eval]") {
  // References from the second test track get a face whose mouth has slid off it; those from the
  // first are held still. Each drift reference keeps its own curve and where its window starts.
  EvalOptions o = small_options();
  o.stride = 40;
  o.drift_references = 4;
  const auto& test = fixture_data().test;
  REQUIRE(test.size() == 2);
  const auto from_second = [&](const Eigen::RowVectorXd& ref) {
    for (Eigen::Index t = 0; t < test[1].rows(); ++t)
      if (test[1].row(t) == ref) return true;
    return false;
  };
  std::vector<Eigen::RowVectorXd> drift_refs;
  GenerateFn generate = [&](const Eigen::RowVectorXd& ref, int frames, int samples, std::uint64_t) {
    Eigen::RowVectorXd frame = ref;
    if (from_second(ref)) {
      const double size = frame_geometry(ref).rms_radius;
      for (int p = 48; p < 68; ++p) frame[2 * p + 1] += 1.5 * size;
    }
    if (frames >= o.drift_frames) drift_refs.push_back(ref);
    TrackMatrix seq = frame.replicate(frames + 1, 1);
    seq.row(0) = ref;
    return std::vector<TrackMatrix>(static_cast<std::size_t>(samples), seq);
  };
  // Calibrated on the test tracks, so the implausible share is measured (as `suhmo eval` fits it).
  const MetricSuite calibrated = MetricSuite::fit(fixture_data().train, test);
  const EvalResult r = evaluate_generator(calibrated, fixture_data().train, test, o, generate);
  REQUIRE(r.drift_by_reference.size() == 4);
  REQUIRE(drift_refs.size() == 4);
  REQUIRE(r.implausible_drift.size() == 3);
  for (std::size_t b = 0; b < r.implausible_drift.size(); ++b) {
    double mean = 0;
    for (const DriftReference& d : r.drift_by_reference) mean += d.implausible_share.at(b) / 4.0;
    CHECK(r.implausible_drift[b] == Approx(mean));  // equal samples and frames per reference
  }
  for (std::size_t k = 0; k < 4; ++k) {
    const DriftReference& d = r.drift_by_reference[k];
    INFO("drift reference " << k);
    CHECK(test[d.origin.sequence].row(d.origin.start) == drift_refs[k]);
    for (double share : d.implausible_share) CHECK(share == (d.origin.sequence == 1 ? 1.0 : 0.0));
  }
  // The text names the worst references by file and frame; the JSON lists all of them.
  const std::vector<FileRow> files{{"a.npy", 0}, {"b.npy", 300}};
  const std::string text = format_eval(r, files);
  CHECK(text.find("worst drift references (largest block's implausible share): b.npy frame 3") != std::string::npos);
  EvalSource source;
  source.tracks = files;
  const std::string json = to_json(r, o, source);
  CHECK(json.find("{\"file\": \"b.npy\", \"frame\": 3") != std::string::npos);
  CHECK(json.find("{\"file\": \"a.npy\", \"frame\": 0, \"implausible_share\": [0, 0, 0]}") != std::string::npos);
}
