#include <doctest/doctest.h>

#include <algorithm>
#include <fstream>
#include <iterator>

#include <cmath>

#include "colony_counts.hpp"
#include "colony_counts_sink.hpp"
#include "combmap/csv.hpp"
#include "combmap/season_time.hpp"
#include "combmap/testing/stage_runner.hpp"

using combmap::CombMap;
using combmap::map::ColonyCountOptions;

namespace {
CombMap CertainMap(int n, combmap::ObservationClass k) {
  CombMap m;
  for (int i = 0; i < n; ++i) {
    combmap::Cell c;
    c.id = i;
    c.class_probabilities[static_cast<int>(k)] = 1;
    c.observations = i % 3 + 1;
    m.cells.push_back(c);
  }
  return m;
}
}  // namespace

TEST_CASE("certain cells count exactly; unmapped cells are reported, not counted into a class") {
  ColonyCountOptions o;
  o.samples = 400;
  o.comb_width_mm = 100;
  o.comb_height_mm = 50;
  const std::int64_t total = combmap::map::CombCells(o);
  const auto c = combmap::map::EstimateColony(CertainMap(100, combmap::ObservationClass::kCappedBrood), o);
  CHECK(c.mapped_cells == 100);
  CHECK(c.unmapped_cells == total - 100);
  CHECK(c.mean[2] == doctest::Approx(100));
  CHECK(c.stddev[2] == doctest::Approx(0));
  CHECK(c.mean[0] == 0);
}

TEST_CASE("unmapped: uniform (the thesis) spreads unmapped cells uniformly with multinomial spread") {
  ColonyCountOptions o;
  o.unmapped = "uniform";
  o.samples = 4000;
  o.comb_width_mm = 100;
  o.comb_height_mm = 50;
  const std::int64_t total = combmap::map::CombCells(o);
  CHECK(total == std::llround(100 * 50 / (std::sqrt(3.0) / 2 * 5.37 * 5.37)));
  const auto c = combmap::map::EstimateColony(CertainMap(100, combmap::ObservationClass::kCappedBrood), o);
  const double u = static_cast<double>(total - 100);
  CHECK(c.unmapped_cells == total - 100);
  CHECK(c.mean[2] == doctest::Approx(100 + u / 7).epsilon(0.02));
  CHECK(c.mean[0] == doctest::Approx(u / 7).epsilon(0.03));
  CHECK(c.stddev[0] == doctest::Approx(std::sqrt(u / 7 * 6 / 7)).epsilon(0.1));
  double sum = 0;
  for (double m : c.mean) sum += m;
  CHECK(sum == doctest::Approx(static_cast<double>(total)));
}

TEST_CASE("uncertain cells give the binomial spread of their beliefs") {
  ColonyCountOptions o;
  o.comb_width_mm = o.comb_height_mm = 0;  // no unmapped cells
  CombMap m;
  for (int i = 0; i < 400; ++i) {
    combmap::Cell c;
    c.class_probabilities[0] = 0.25f;
    c.class_probabilities[6] = 0.75f;
    m.cells.push_back(c);
  }
  const auto c = combmap::map::EstimateColony(m, o);
  CHECK(c.mean[0] == doctest::Approx(100).epsilon(0.02));
  CHECK(c.stddev[0] == doctest::Approx(std::sqrt(400 * 0.25 * 0.75)).epsilon(0.1));
  CHECK(c.mean[3] == 0);
}

TEST_CASE("observation histogram counts cells per number of observations") {
  const auto h = combmap::map::ObservationHistogram(CertainMap(9, combmap::ObservationClass::kEgg));
  CHECK(h == std::vector<std::int64_t>{0, 3, 3, 3});
}

TEST_CASE("map.counts says each row's time and its forecast's as the season's epoch + time_days, ISO-8601 UTC") {
  combmap::testing::TempDir dir;
  {
    combmap::testing::StageRunner runner("map.counts", "{samples: 50, plot: false}", {}, dir.path(),
                                         combmap::ParseIsoUtc("2026-05-01T00:00:00Z"));
    CombMap m = CertainMap(10, combmap::ObservationClass::kHoney);
    m.last_scan_id = 0;
    m.time_days = 1.5;
    CombMap forecast = m;
    forecast.time_days = 6.5;
    runner.Process({0, combmap::MessageKey::kWholeScan}, {{"map", combmap::Packet::Make(m)}, {"forecast", combmap::Packet::Make(forecast)}});
    m.last_scan_id = 1;
    m.time_days = 2.0 + 0.25 / 86400;  // 250 ms after midnight: time_days exact in the file, time_utc to the ms
    runner.Process({1, combmap::MessageKey::kWholeScan}, {{"map", combmap::Packet::Make(m)}});
    runner.EndOfStream();
  }
  std::ifstream in(dir.path() / "colony_counts.csv");
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) {
    rows.emplace_back();
    REQUIRE(combmap::csv::SplitRecord(line, &rows.back()));
  }
  REQUIRE(rows.size() == 3);
  const auto column = [&](const std::string& name) {
    const auto at = std::find(rows[0].begin(), rows[0].end(), name);
    REQUIRE(at != rows[0].end());
    return static_cast<std::size_t>(at - rows[0].begin());
  };
  CHECK(rows[1][column("time_utc")] == "2026-05-02T12:00:00.000Z");
  CHECK(rows[1][column("forecast_time_utc")] == "2026-05-07T12:00:00.000Z");
  CHECK(rows[2][column("time_utc")] == "2026-05-03T00:00:00.250Z");
  CHECK(rows[2][column("forecast_time_utc")].empty());  // no forecast for that scan
  CHECK(std::stod(rows[2][column("time_days")]) == 2.0 + 0.25 / 86400);
  CHECK(rows[0].back() == "forecast_time_utc");  // appended: the earlier columns keep their places
}

TEST_CASE("map.counts writes one row per scan and resumes by dropping later rows once the run goes on, not before") {
  combmap::testing::TempDir dir;
  {
    combmap::testing::StageRunner runner("map.counts", "{samples: 50}", {}, dir.path());
    for (int s = 0; s < 3; ++s) {
      CombMap m = CertainMap(10, combmap::ObservationClass::kHoney);
      m.last_scan_id = s;
      m.time_days = s + 0.3719907407407407;  // not a round number of seconds: the resume keeps the row's text
      runner.Process({s, combmap::MessageKey::kWholeScan}, {{"map", combmap::Packet::Make(m)}});
    }
    runner.EndOfStream();
  }
  CHECK(std::filesystem::file_size(dir.path() / "colony_counts.png") > 1000);
  CHECK(std::filesystem::file_size(dir.path() / "observations_per_cell.png") > 1000);
  auto rows = combmap::map::ReadColonyCounts(dir.path() / "colony_counts.csv");
  REQUIRE(rows.size() == 3);
  CHECK(rows[2].now.time_days == 2.3719907407407407);
  const auto lines = [&] {
    std::ifstream in(dir.path() / "colony_counts.csv");
    std::vector<std::string> l;
    for (std::string line; std::getline(in, line);) l.push_back(line);
    return l;
  };
  const auto before = lines();
  CHECK_FALSE(rows[2].forecast);
  combmap::testing::StageRunner resumed("map.counts", "{samples: 50, plot: false}", {}, dir.path());
  CHECK(resumed.stage().CheckpointedScan() == std::optional<std::int64_t>(2));
  resumed.stage().RestoreCheckpoint(1);
  // Restoring writes nothing (a resume can still be refused after it).
  CHECK(combmap::map::ReadColonyCounts(dir.path() / "colony_counts.csv").size() == 3);
  resumed.EndOfStream();
  CHECK(combmap::map::ReadColonyCounts(dir.path() / "colony_counts.csv").size() == 2);
  // The rows kept are rewritten as they were, time_utc included.
  const auto after = lines();
  REQUIRE(after.size() == 3);
  CHECK(after[1] == before[1]);
  CHECK(after[2] == before[2]);
  // The histogram of the latest map is kept through the resume.
  std::ifstream histogram(dir.path() / "observations_per_cell.csv");
  const std::string text((std::istreambuf_iterator<char>(histogram)), std::istreambuf_iterator<char>());
  CHECK(text == "observations,cells\n0,0\n1,4\n2,3\n3,3\n");
}
