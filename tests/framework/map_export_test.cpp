// The map's open exports, read back without combmap: SQLite through Python's sqlite3, and the CSV.
#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "combmap/map_io.hpp"
#include "combmap/season_time.hpp"
#include "test_util.hpp"

using combmap::test::Fixture;
using combmap::test::RunCli;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream s(line);
  for (std::string x; std::getline(s, x, ',');) f.push_back(x);
  return f;
}

// A small simulated map run (the resume fixture), once for every case here.
const fs::path& MapRun() {
  static combmap::testing::TempDir dir;
  static const bool done = [] {
    const auto r = RunCli("run " + Fixture("pipelines/resume_map.yaml").string() +
                          " --quiet --set gantry.season_days=1.5 --out " + dir.path().string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    return true;
  }();
  (void)done;
  return dir.path();
}

}  // namespace

// Both exports read the one map run MapRun() makes per process: ctest runs them as one test.
TEST_SUITE_BEGIN("one process: map export");

TEST_CASE("map export --format sqlite: Python's sqlite3 reads cells, beliefs, edges, scans and observations as in the map") {
  const fs::path run = MapRun();
  const fs::path db = run / "map.sqlite", dump = run / "map_sqlite.json";
  const auto r = RunCli("map export " + (run / "map").string() + " --format sqlite --epoch 2026-05-01T00:00:00Z --out " +
                        db.string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const fs::path reader = fs::path(COMBMAP_FIXTURE_DIR).parent_path() / "framework" / "read_map_sqlite.py";
  const std::string read = "/usr/bin/python3 " + reader.string() + " " + db.string() + " " + dump.string();
  REQUIRE(std::system(read.c_str()) == 0);
  const auto j = nlohmann::json::parse(std::ifstream(dump));
  const combmap::CombMap m = combmap::ReadMapFile(run / "map" / "latest.cmap");
  const double epoch = combmap::ParseIsoUtc("2026-05-01T00:00:00Z");

  CHECK(j["info"]["side"] == m.side);
  CHECK(j["info"]["last_scan_id"] == m.last_scan_id);
  CHECK(j["info"]["time_utc"] == combmap::SeasonTimeUtc(m.time_days, epoch));
  CHECK(j["classes"].size() == combmap::kNumObservationClasses);
  REQUIRE(j["cells"].size() == m.cells.size());
  REQUIRE(!m.cells.empty());
  std::map<std::int64_t, const combmap::Cell*> by_id;
  for (const auto& c : m.cells) by_id[c.id] = &c;
  for (const auto& row : j["cells"]) {
    const combmap::Cell& c = *by_id.at(row["cell_id"].get<std::int64_t>());
    CHECK(row["x_mm"].get<double>() == c.position_mm.x());
    CHECK(row["y_mm"].get<double>() == c.position_mm.y());
    CHECK(row["cov_xy_mm2"].get<double>() == c.position_covariance_mm2(0, 1));
    CHECK(row["cov_yy_mm2"].get<double>() == c.position_covariance_mm2(1, 1));
    CHECK(row["class"] == std::string(combmap::ToString(c.summary.predicted_class)));
    CHECK(row["observations"] == c.observations);
    CHECK(row["confirmed"] == int(c.confirmed));
    CHECK(row["last_observed_utc"] == combmap::SeasonTimeUtc(c.last_observed_days, epoch));
  }
  CHECK(j["edges"].size() == m.edges.size());
  CHECK(j["edges"][0][0] == m.edges.front().first);
  CHECK(j["belief_states"].size() == m.cells.size() * m.state_names.size());

  // One row per snapshot of the history; each scan's observations are the cells it detected.
  std::size_t snapshots = 0;
  for (const auto& e : fs::directory_iterator(run / "map")) {
    snapshots += e.path().filename().string().starts_with("scan_") && e.path().extension() == ".cmap";
  }
  REQUIRE(snapshots >= 2);
  REQUIRE(j["scans"].size() == snapshots);
  for (const auto& scan : j["scans"]) {
    const fs::path snapshot = run / "map" / scan["snapshot"].get<std::string>();
    const combmap::CombMap s = combmap::ReadMapFile(snapshot);
    CHECK(scan["scan_id"] == s.last_scan_id);
    CHECK(scan["cells"] == s.cells.size());
    CHECK(scan["time_utc"] == combmap::SeasonTimeUtc(s.time_days, epoch));
    std::size_t detected = 0;
    for (const auto& c : s.cells) detected += c.last_seen_scan == s.last_scan_id;
    std::size_t rows = 0;
    for (const auto& o : j["observations"]) rows += o["scan_id"] == s.last_scan_id;
    CHECK(rows == detected);
    const auto& beliefs = j["beliefs"][std::to_string(s.last_scan_id)];
    CHECK(beliefs.size() == s.cells.size());
    for (const auto& c : s.cells) {
      const auto& p = beliefs[std::to_string(c.id)];
      for (int k = 0; k < combmap::kNumObservationClasses; ++k) CHECK(p[k].get<double>() == c.class_probabilities[k]);
    }
  }
  CHECK(j["capped_per_scan"].is_array());
  CHECK(j["neighbours_of_first"].size() > 0);
}

TEST_CASE("map export --format csv carries class probabilities, position covariance and ISO-8601 times") {
  const fs::path run = MapRun();
  const auto r = RunCli("map export " + (run / "map").string() + " --format csv --out " + (run / "cells.csv").string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  std::ifstream in(run / "cells.csv");
  std::string header, line;
  std::getline(in, header);
  const auto h = Split(header);
  auto col = [&](const std::string& name) {
    const auto it = std::find(h.begin(), h.end(), name);
    REQUIRE_MESSAGE(it != h.end(), name);
    return static_cast<std::size_t>(it - h.begin());
  };
  const std::size_t p_egg = col("p_egg"), p_other = col("p_other"), cov_xx = col("cov_xx_mm2"), utc = col("last_seen_utc");
  const combmap::CombMap m = combmap::ReadMapFile(run / "map" / "latest.cmap");
  std::size_t n = 0;
  while (std::getline(in, line)) {
    const auto f = Split(line);
    const combmap::Cell& c = m.cells[n++];
    double sum = 0;
    for (std::size_t k = p_egg; k <= p_other; ++k) sum += std::stod(f[k]);
    CHECK(sum == doctest::Approx(1.0).epsilon(1e-4));
    CHECK(std::stod(f[cov_xx]) == doctest::Approx(c.position_covariance_mm2(0, 0)).epsilon(1e-5));
    // No season_epoch in the fixture pipeline: the Unix epoch.
    CHECK(f[utc] == combmap::SeasonTimeUtc(c.last_observed_days, 0));
  }
  CHECK(n == m.cells.size());
  const auto no_out = RunCli("map export " + (run / "map").string() + " --format sqlite");
  CHECK(no_out.exit_code == 2);
  CHECK(no_out.output.find("--out") != std::string::npos);
  const auto bad_epoch = RunCli("map export " + (run / "map").string() + " --epoch 2100-01-01");
  CHECK(bad_epoch.exit_code == 2);
  CHECK(bad_epoch.output.find("--epoch") != std::string::npos);
  CHECK(bad_epoch.output.find("'2100-01-01' is out of range") != std::string::npos);
}

TEST_SUITE_END();

TEST_CASE("ISO-8601 UTC: parsed with offsets and fractions, printed to the millisecond") {
  CHECK(combmap::ParseIsoUtc("1970-01-02") == 86400);
  CHECK(combmap::ParseIsoUtc("2026-05-01T06:30:00Z") == combmap::ParseIsoUtc("2026-05-01T08:30:00+02:00"));
  CHECK(combmap::FormatIsoUtc(combmap::ParseIsoUtc("2026-05-01T06:30:00.25Z")) == "2026-05-01T06:30:00.250Z");
  CHECK(combmap::SeasonTimeUtc(1.5, combmap::ParseIsoUtc("2026-02-28")) == "2026-03-01T12:00:00.000Z");
  CHECK_THROWS_WITH(combmap::ParseIsoUtc("May 1st"), doctest::Contains("'May 1st' is not an ISO-8601 time"));
  CHECK_THROWS_WITH(combmap::ParseIsoUtc("2026-02-30"), doctest::Contains("no such date"));
  // A time with no four-digit year (a corrupt time_days) has no ISO-8601 form: an empty field.
  CHECK(combmap::FormatIsoUtc(combmap::ParseIsoUtc("9999-12-31T23:59:59Z")) == "9999-12-31T23:59:59.000Z");
  CHECK(combmap::FormatIsoUtc(combmap::ParseIsoUtc("0001-01-01")) == "0001-01-01T00:00:00.000Z");
  CHECK(combmap::SeasonTimeUtc(1e300, 0).empty());
  CHECK(combmap::SeasonTimeUtc(-1e9, 0).empty());
  CHECK(combmap::FormatIsoUtc(std::nan("")).empty());
}

TEST_CASE("a season's epoch is ISO-8601 from 1970 to before 2100; anything else is refused naming the text and the bound") {
  CHECK(combmap::ParseSeasonEpoch("2026-05-01T00:00:00Z") == 1777593600);
  CHECK(combmap::ParseSeasonEpoch("1970-01-01") == 0);
  CHECK_THROWS_WITH(combmap::ParseSeasonEpoch("1969-12-31T23:59:59Z"),
                    doctest::Contains("'1969-12-31T23:59:59Z' is out of range: a season's epoch is from 1970-01-01T00:00:00Z"));
  CHECK_THROWS_WITH(combmap::ParseSeasonEpoch("2100-01-01"), doctest::Contains("to before 2100-01-01T00:00:00Z"));
  CHECK_THROWS_WITH(combmap::ParseSeasonEpoch("spring"), doctest::Contains("'spring' is not an ISO-8601 time"));
}
