// Tests of the validation split by identity and of the dataset fingerprint (data/split.hpp).
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <set>
#include <unistd.h>

#include "data/dataset.hpp"
#include "data/npy.hpp"
#include "data/split.hpp"

using namespace suhmo;
using namespace suhmo::data;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

Track track(const std::string& identity, const std::string& file) {
  Track t;
  t.frames = TrackMatrix::Constant(3, kFrameDim, 1.0);
  t.identity = identity;
  t.file = file;
  return t;
}

std::vector<Track> people(int n, int clips_each = 2) {
  std::vector<Track> out;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < clips_each; ++k) out.push_back(track("person" + std::to_string(i), "p" + std::to_string(i) + "_" + std::to_string(k)));
  return out;
}

template <class F>
std::string error_of(F f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("validation split: whole identities, deterministic, independent of track order", "[data][split]") {
  std::vector<Track> tracks = people(10);
  const ValidationSplit a = split_validation(tracks, 0.2, "ds");
  REQUIRE(a.validation_identities.size() == 2);
  CHECK(a.train_identities == 8);
  CHECK(a.validation.size() == 4);  // both clips of each held-out person
  CHECK(a.train.size() == 16);
  std::set<std::string> train_ids;
  for (const Track& t : a.train) train_ids.insert(t.identity);
  for (const Track& t : a.validation) CHECK(train_ids.count(t.identity) == 0);

  std::reverse(tracks.begin(), tracks.end());
  const ValidationSplit b = split_validation(tracks, 0.2, "ds");
  CHECK(b.validation_identities == a.validation_identities);

  // A larger share holds out a superset: growing the share never swaps people.
  const ValidationSplit c = split_validation(people(10), 0.5, "ds");
  for (const std::string& id : a.validation_identities)
    CHECK(std::count(c.validation_identities.begin(), c.validation_identities.end(), id) == 1);
}

TEST_CASE("validation split: counts, share 0, at least one identity", "[data][split]") {
  CHECK(validation_identity_count(0, 17) == 0);
  CHECK(validation_identity_count(0.2, 17) == 3);
  CHECK(validation_identity_count(0.01, 17) == 1);
  CHECK(validation_identity_count(0.2, 2) == 1);
  const ValidationSplit none = split_validation(people(3), 0, "ds");
  CHECK(none.validation.empty());
  CHECK(none.train.size() == 6);
  CHECK(none.train_identities == 3);
  // Share 0 needs no identities at all.
  std::vector<Track> anonymous{track("", "a"), track("", "b")};
  CHECK(split_validation(anonymous, 0, "ds").train.size() == 2);
}

TEST_CASE("validation split: errors name the share or the dataset", "[data][split]") {
  CHECK_THAT(error_of([] { split_validation(people(1), 0.2, "ds"); }),
             Contains("--validation-share 0.2") && Contains("all 1 training identities") && Contains("'ds'"));
  CHECK_THAT(error_of([] { split_validation(people(3), 0.9, "ds"); }), Contains("leaving none to train on"));
  CHECK_THAT(error_of([] { split_validation(people(3), 1.0, "ds"); }), Contains("--validation-share must be in [0, 1)"));
  CHECK_THAT(error_of([] { split_validation(people(3), -0.1, "ds"); }), Contains("--validation-share"));
  std::vector<Track> anonymous{track("", "a.npy"), track("", "b.npy")};
  CHECK_THAT(error_of([&] { split_validation(anonymous, 0.2, "mydata"); }),
             Contains("'mydata'") && Contains("a.npy") && Contains("'identity'"));
  // A recorded list (resume) must still match the data.
  CHECK_THAT(error_of([] { split_validation(people(3), std::vector<std::string>{"nobody"}, "ds"); }), Contains("'nobody'"));
  const ValidationSplit again = split_validation(people(3), std::vector<std::string>{"person1"}, "ds");
  CHECK(again.validation.size() == 2);
  CHECK(again.train_identities == 2);
}

TEST_CASE("validation split: identity lists round-trip", "[data][split]") {
  CHECK(parse_identities(join_identities({"a", "b c", "d"})) == std::vector<std::string>{"a", "b c", "d"});
  CHECK(parse_identities("").empty());
  CHECK(join_identities({}).empty());
  CHECK_THAT(error_of([] { join_identities({"a,b"}); }), Contains("comma"));
}

TEST_CASE("validation split: the bundled dataset holds out 3 of its 17 train identities", "[data][split]") {
  const std::vector<Track> train = load_dataset(SUHMO_LANDMARKS, "train");
  const ValidationSplit s = split_validation(train, kDefaultValidationShare, SUHMO_LANDMARKS);
  CHECK(s.validation_identities.size() == 3);
  CHECK(s.train_identities == 14);
  CHECK(s.train.size() + s.validation.size() == train.size());
  for (const Track& t : s.validation) CHECK(t.split == "train");  // never the test split
}

TEST_CASE("dataset fingerprint: changes with any byte of a track or the manifest", "[data][split]") {
  const fs::path dir = fs::temp_directory_path() / ("suhmo_fingerprint_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "train");
  std::vector<double> frames(4 * kFrameDim, 1.0);
  write_npy((dir / "train/a.npy").string(), {4, 68, 2}, frames.data());
  write_npy((dir / "train/b.npy").string(), {4, 68, 2}, frames.data());
  std::ofstream(dir / "manifest.csv") << "file,identity,split\ntrain/a.npy,x,train\ntrain/b.npy,y,train\n";
  const std::string f0 = dataset_fingerprint(dir.string());
  CHECK(f0.size() == 16);
  CHECK(dataset_fingerprint(dir.string()) == f0);
  frames[7] = 1.5;
  write_npy((dir / "train/b.npy").string(), {4, 68, 2}, frames.data());
  const std::string f1 = dataset_fingerprint(dir.string());
  CHECK(f1 != f0);
  std::ofstream(dir / "manifest.csv") << "file,identity,split\ntrain/a.npy,x,train\ntrain/b.npy,z,train\n";
  CHECK(dataset_fingerprint(dir.string()) != f1);
  fs::remove_all(dir);
  CHECK(dataset_fingerprint(SUHMO_LANDMARKS).size() == 16);
}
