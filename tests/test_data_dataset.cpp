// Tests of manifest parsing and dataset loading (shapes, splits, NaN repair, the shared data).
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <unistd.h>

#include "data/dataset.hpp"
#include "data/manifest.hpp"
#include "data/npy.hpp"
#include "tests/temp_dir.hpp"

using namespace suhmo;
using namespace suhmo::data;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {


void write_text(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// T frames where point i of frame t is (t + i, 2t - i): distinct, easy to check after repair.
TrackMatrix ramp(int T) {
  TrackMatrix m(T, kFrameDim);
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < kNumLandmarks; ++i) m(t, 2 * i) = t + i, m(t, 2 * i + 1) = 2 * t - i;
  return m;
}

void write_track(const std::string& path, const TrackMatrix& m, bool flat = false) {
  const std::vector<std::size_t> shape =
      flat ? std::vector<std::size_t>{std::size_t(m.rows()), 136} : std::vector<std::size_t>{std::size_t(m.rows()), 68, 2};
  write_npy(path, shape, m.data());
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

TEST_CASE("manifest: quoted fields with commas, quotes and newlines", "[data]") {
  std::vector<std::size_t> lines;
  const auto rec = parse_csv("a,b,c\r\n\"x, y\",\"say \"\"hi\"\"\",\"two\nlines\"\n\nlast,,\n", "m.csv", &lines);
  REQUIRE(rec.size() == 3);
  CHECK(rec[1] == std::vector<std::string>{"x, y", "say \"hi\"", "two\nlines"});
  CHECK(rec[2] == std::vector<std::string>{"last", "", ""});
  CHECK(lines == std::vector<std::size_t>{1, 2, 5});
  CHECK_THAT(error_of([] { parse_csv("a\n\"open", "m.csv"); }), Contains("m.csv") && Contains("unterminated"));
  CHECK_THAT(error_of([] { parse_csv("a\nx\"y\n", "m.csv"); }), Contains("line 2") && Contains("stray"));
}

TEST_CASE("manifest: read, validate and write back", "[data]") {
  const fs::path dir = suhmo::test::temp_dir("manifest");
  write_text(dir / "a.npy", "");
  write_text(dir / "b.npy", "");
  const std::string m = dir / "manifest.csv";
  write_text(m, "file,identity,fps,split,width,height,license_note\n"
                "a.npy,anna,25,train,512,512,\"MIT; research use, only\"\n"
                "b.npy,bob,30,test,,,none\n");
  const Manifest man = read_manifest(m);
  REQUIRE(man.rows.size() == 2);
  CHECK(man.rows[0].identity == "anna");
  CHECK(man.rows[0].get("license_note") == "MIT; research use, only");
  CHECK(man.rows[1].fps == 30);
  CHECK(man.rows[1].width == 0);
  CHECK(man.rows[1].line == 3);

  write_manifest(dir / "copy.csv", man.rows);
  const Manifest again = read_manifest(dir / "copy.csv");
  REQUIRE(again.rows.size() == 2);
  CHECK(again.rows[0].get("license_note") == "MIT; research use, only");
  CHECK(again.rows[1].split == "test");

  const auto error_with = [&](const std::string& text) {
    write_text(m, text);
    return error_of([&] { read_manifest(m); });
  };
  CHECK_THAT(error_with(""), Contains("manifest.csv") && Contains("no header"));
  CHECK_THAT(error_with("identity,split\nanna,train\n"), Contains("required column 'file'"));
  CHECK_THAT(error_with("file,fps\na.npy,fast\n"), Contains("line 2") && Contains("'fast' is not a number"));
  CHECK_THAT(error_with("file,fps\na.npy,25\nb.npy,-25\n"), Contains("line 3") && Contains("positive"));
  CHECK_THAT(error_with("file,width\na.npy,12px\n"), Contains("'width'"));
  CHECK_THAT(error_with("file,split\na.npy\n"), Contains("line 2") && Contains("1 fields"));
  CHECK_THAT(error_with("file\na.npy\nmissing.npy\n"), Contains("line 3") && Contains("does not exist"));
  CHECK_THAT(error_with("file\na.npy\n./a.npy\n"), Contains("listed twice"));
  CHECK_THAT(error_with("file,file\na.npy,a.npy\n"), Contains("duplicate column"));
}

TEST_CASE("dataset: [T,68,2] and [T,136] files, sorted folder listing", "[data]") {
  const fs::path dir = suhmo::test::temp_dir("shapes");
  write_track(dir / "b.npy", ramp(12), true);
  write_track(dir / "a.npy", ramp(20));
  const auto tracks = load_dataset(dir.string());
  REQUIRE(tracks.size() == 2);
  CHECK(tracks[0].file == "a.npy");
  CHECK(tracks[0].frames == ramp(20));
  CHECK(tracks[1].frames == ramp(12));
  CHECK_THAT(error_of([&] { load_dataset(dir.string(), "train"); }), Contains("no manifest"));

  const std::vector<float> bad(5 * 68 * 3);
  write_npy(dir / "c.npy", {5, 68, 3}, bad.data());
  CHECK_THAT(error_of([&] { load_dataset(dir.string()); }), Contains("c.npy") && Contains("(5, 68, 3)"));
  write_npy(dir / "c.npy", {1, 68, 2}, bad.data());
  CHECK_THAT(error_of([&] { load_dataset(dir.string()); }), Contains("c.npy") && Contains("at least 2"));
}

TEST_CASE("dataset: empty folder, missing folder", "[data]") {
  const fs::path dir = suhmo::test::temp_dir("empty");
  CHECK_THAT(error_of([&] { load_dataset(dir.string()); }), Contains("no .npy files"));
  CHECK_THAT(error_of([] { load_dataset("/nonexistent/folder"); }), Contains("does not exist"));
}

TEST_CASE("dataset: split selection through the manifest", "[data]") {
  const fs::path dir = suhmo::test::temp_dir("splits");
  write_track(dir / "a.npy", ramp(12));
  write_track(dir / "b.npy", ramp(14));
  write_text(dir / "manifest.csv", "file,identity,split,frames\na.npy,anna,train,12\nb.npy,bob,test,14\n");
  CHECK(load_dataset(dir.string()).size() == 2);
  const auto test = load_dataset(dir.string(), "test");
  REQUIRE(test.size() == 1);
  CHECK(test[0].identity == "bob");
  CHECK_THAT(error_of([&] { load_dataset(dir.string(), "valid"); }), Contains("'valid'") && Contains("'test', 'train'"));
  write_text(dir / "manifest.csv", "file,frames\na.npy,13\n");
  CHECK_THAT(error_of([&] { load_dataset(dir.string()); }), Contains("a.npy") && Contains("manifest says 13"));
}

TEST_CASE("dataset: NaN gaps up to 3 frames are interpolated, longer ones split", "[data]") {
  TrackMatrix m = ramp(40);
  m(5, 7) = kNaN;                 // one coordinate is enough to make the frame missing
  m.middleRows(10, 3).setConstant(kNaN);
  const auto one = repair_nan_gaps(m, {}, "x");
  REQUIRE(one.size() == 1);
  CHECK(one[0].frames.isApprox(ramp(40)));  // the ramp is linear, so interpolation restores it

  m.middleRows(20, 4).setConstant(kNaN);  // 4 > 3: split
  m.topRows(2).setConstant(kNaN);         // leading frames trimmed
  m.bottomRows(1).setConstant(kNaN);      // trailing frame trimmed
  const auto two = repair_nan_gaps(m, {}, "x");
  REQUIRE(two.size() == 2);
  CHECK(two[0].start_frame == 2);
  CHECK(two[0].frames.rows() == 18);
  CHECK(two[1].start_frame == 24);
  CHECK(two[1].frames.rows() == 15);
  CHECK(two[1].frames.isApprox(ramp(40).middleRows(24, 15)));

  NanPolicy strict;
  strict.min_piece_frames = 16;  // the first piece (18) stays, the second (15) goes
  const auto kept = repair_nan_gaps(m, strict, "x");
  REQUIRE(kept.size() == 1);
  CHECK(kept[0].start_frame == 2);
}

TEST_CASE("dataset: NaN-only and Inf tracks are errors naming the file", "[data]") {
  const fs::path dir = suhmo::test::temp_dir("nan");
  TrackMatrix m = ramp(10);
  m.setConstant(kNaN);
  write_track(dir / "dead.npy", m);
  CHECK_THAT(error_of([&] { load_dataset(dir.string()); }), Contains("dead.npy") && Contains("no frame without NaN"));
  fs::remove(dir / "dead.npy");
  m = ramp(10);
  m(3, 3) = std::numeric_limits<double>::infinity();
  write_track(dir / "inf.npy", m);
  CHECK_THAT(error_of([&] { load_dataset(dir.string()); }), Contains("inf.npy") && Contains("frame 3"));
}

TEST_CASE("dataset: the bundled real landmarks load (train split)", "[data]") {
  const std::string dir = SUHMO_LANDMARKS;
  const auto train = load_dataset(dir, "train");
  CHECK(train.size() == 28);
  long frames = 0;
  for (const Track& t : train) {
    frames += t.frames.rows();
    CHECK(t.split == "train");
    CHECK(t.frames.allFinite());
    CHECK(t.width > 0);
  }
  CHECK(frames == 12285);
}
