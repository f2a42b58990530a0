// Tests of snapshot selection (metrics/selection.hpp): the rule on a fake score sequence, the
// validation log's rows, and a resumed run's log.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <unistd.h>

#include "metrics/selection.hpp"

using namespace suhmo::metrics;
namespace fs = std::filesystem;

namespace {

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

SnapshotScore score(double selection) {
  return {{{"kmd_40", selection * 2}, {"speed_ratio", 1.0}}, selection, selection > 2 ? "too slow, by far" : ""};
}

fs::path temp_file(const std::string& tag) {
  const fs::path dir = fs::temp_directory_path() / ("suhmo_selection_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / (tag + ".csv");
  fs::remove(p);
  return p;
}

}  // namespace

TEST_CASE("selection: a run whose late snapshots degrade keeps an earlier one", "[metrics][selection]") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Improves, then degrades (late snapshots collapse): the third snapshot stays selected.
  const std::vector<double> scores{4.0, 2.5, 1.2, 1.2, 6.0, 40.0, nan, std::numeric_limits<double>::infinity()};
  SelectionLog log(temp_file("degrade").string(), 0);
  std::vector<bool> best;
  for (std::size_t i = 0; i < scores.size(); ++i) best.push_back(log.add(static_cast<std::int64_t>(i + 1) * 1000, score(scores[i])));
  CHECK(best == std::vector<bool>{true, true, true, false, false, false, false, false});
  REQUIRE(log.best_iteration());
  CHECK(*log.best_iteration() == 3000);  // the tie at 4000 does not replace it: earlier wins
  CHECK(*log.best_score() == 1.2);
}

TEST_CASE("selection: non-finite scores are never selected", "[metrics][selection]") {
  CHECK_FALSE(better_snapshot(std::numeric_limits<double>::quiet_NaN(), std::nullopt));
  CHECK_FALSE(better_snapshot(std::numeric_limits<double>::infinity(), std::nullopt));
  CHECK(better_snapshot(100.0, std::nullopt));
  CHECK(better_snapshot(1.0, 2.0));
  CHECK_FALSE(better_snapshot(2.0, 2.0));
  SelectionLog log(temp_file("nan").string(), 0);
  CHECK_FALSE(log.add(1000, score(std::numeric_limits<double>::quiet_NaN())));
  CHECK_FALSE(log.best_iteration());
}

TEST_CASE("selection: validation.csv rows, and a resumed log drops the replayed rows", "[metrics][selection]") {
  const fs::path p = temp_file("log");
  {
    SelectionLog log(p.string(), 0);
    log.add(1000, score(3));
    log.add(2000, score(1));
    log.add(3000, score(2));
  }
  CHECK(read(p) ==
        "iteration,kmd_40,speed_ratio,selection,best,note\n"
        "1000,6,1,3,1,too slow; by far\n"
        "2000,2,1,1,1,\n"
        "3000,4,1,2,0,\n");
  {
    // Resumed from the checkpoint at 1500: the rows after it are replayed, so they go.
    SelectionLog log(p.string(), 1500);
    CHECK(log.rows() == 1);
    CHECK(*log.best_iteration() == 1000);
    CHECK(read(p) == "iteration,kmd_40,speed_ratio,selection,best,note\n1000,6,1,3,1,too slow; by far\n");
    CHECK(log.add(2000, score(1)));
  }
  {
    SelectionLog log(p.string(), 5000);
    CHECK(log.rows() == 2);
    CHECK(*log.best_iteration() == 2000);
    // Other metric columns than the file's: refused, naming the file.
    SnapshotScore other{{{"fmd_40", 1.0}}, 0.5, ""};
    CHECK_THROWS_WITH(log.add(3000, other), Catch::Contains(p.string()));
    CHECK(log.rows() == 2);
  }
  // A row cut short by a kill is dropped on reading.
  std::ofstream(p, std::ios::app) << "3000,4,1,2,0";
  SelectionLog log(p.string(), 5000);
  CHECK(log.rows() == 2);
  std::ofstream(p) << "a,b\n1,2\n";
  CHECK_THROWS_WITH(SelectionLog(p.string(), 5000), Catch::Contains(p.string()) && Catch::Contains("not a validation log"));
  fs::remove_all(p.parent_path());
}
