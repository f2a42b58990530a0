// Tests of the procedural dataset (data/synth.hpp, `suhmo synth`): determinism, plausible
// geometry and motion, and that its output loads like the real data.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <unistd.h>

#include "data/dataset.hpp"
#include "data/preprocess.hpp"
#include "data/synth.hpp"
#include "tests/temp_dir.hpp"

using namespace suhmo;
using namespace suhmo::data;
namespace fs = std::filesystem;

namespace {

std::string temp_dir(const std::string& tag) { return (suhmo::test::temp_dir("synth") / tag).string(); }

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

SynthOptions small() {
  SynthOptions o;
  o.clips = 4;
  o.frames = 250;  // 10 s: several blinks and speech bursts
  o.seed = 7;
  return o;
}

}  // namespace

TEST_CASE("synth: same seed gives identical bytes, another seed different data", "[data]") {
  const std::string a = temp_dir("a"), b = temp_dir("b");
  write_synthetic_dataset(a, small());
  write_synthetic_dataset(b, small());
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    ++files;
    CHECK(file_bytes(e.path()) == file_bytes(fs::path(b) / fs::relative(e.path(), a)));
  }
  CHECK(files == 5);  // 4 tracks + manifest

  SynthOptions other = small();
  other.seed = 8;
  CHECK_FALSE(synthesise(other)[0].frames.isApprox(synthesise(small())[0].frames));

  CHECK_THROWS_WITH(write_synthetic_dataset(a, small()), Catch::Matchers::Contains("not empty"));
  CHECK_NOTHROW(write_synthetic_dataset(a, small(), true));
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST_CASE("synth: output loads with load_dataset, split by identity", "[data]") {
  const std::string dir = temp_dir("load");
  const SynthSummary s = write_synthetic_dataset(dir, small());
  CHECK(s.train_clips == 3);
  CHECK(s.test_clips == 1);
  const auto train = load_dataset(dir, "train"), test = load_dataset(dir, "test");
  REQUIRE(train.size() == 3);
  REQUIRE(test.size() == 1);
  for (const Track& t : train) {
    CHECK(t.frames.rows() == 250);
    CHECK(t.identity != test[0].identity);
    CHECK(t.width == 512);
  }
  fs::remove_all(dir);
}

TEST_CASE("synth: faces are plausible: IOD, eye sides, blinks, speech, motion", "[data]") {
  for (const Track& t : synthesise(small())) {
    INFO(t.file);
    int blink_frames = 0, open_mouth_frames = 0, right_eye_left = 0;
    double iod_sum = 0;
    for (Eigen::Index f = 0; f < t.frames.rows(); ++f) {
      const auto row = t.frames.row(f);
      const double iod = inter_ocular_distance(row);
      iod_sum += iod;
      CHECK(iod > 45);
      CHECK(iod < 135);
      right_eye_left += landmark_mean(row, 36, 41).x() < landmark_mean(row, 42, 47).x();
      const double eye_open = (landmark_mean(row, 40, 41) - landmark_mean(row, 37, 38)).norm() / iod;
      blink_frames += eye_open < 0.05;
      open_mouth_frames += (landmark_mean(row, 66, 66) - landmark_mean(row, 62, 62)).norm() / iod > 0.1;
      CHECK(row.minCoeff() > 0);
      CHECK(row.maxCoeff() < 512);
    }
    CHECK(right_eye_left == t.frames.rows());  // subject's left eye on the image right
    CHECK(blink_frames >= 2);
    CHECK(blink_frames < 60);
    CHECK(open_mouth_frames > 10);
    const double mean_iod = iod_sum / t.frames.rows();
    const double speed = landmark_speed(t.frames).mean() / mean_iod;
    CHECK(speed > 0.005);  // moving, like the real tracks (train mean 0.024 per frame)
    CHECK(speed < 0.06);
  }
}

TEST_CASE("synth: bad options are refused with a message naming them", "[data]") {
  using Catch::Matchers::Contains;
  SynthOptions o = small();
  o.clips = 1;
  CHECK_THROWS_WITH(validate(o), Contains("--clips"));
  o = small();
  o.frames = 10;
  CHECK_THROWS_WITH(validate(o), Contains("--frames"));
  o = small();
  o.test_clips = 4;
  CHECK_THROWS_WITH(validate(o), Contains("--test-clips"));
  o = small();
  o.width = 10;
  CHECK_THROWS_WITH(validate(o), Contains("--width"));
}
