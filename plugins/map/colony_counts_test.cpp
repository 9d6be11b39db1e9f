#include <doctest/doctest.h>

#include <fstream>
#include <iterator>

#include <cmath>

#include "colony_counts.hpp"
#include "colony_counts_sink.hpp"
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

TEST_CASE("map.counts writes one row per scan and resumes by dropping later rows once the run goes on, not before") {
  combmap::testing::TempDir dir;
  {
    combmap::testing::StageRunner runner("map.counts", "{samples: 50}", {}, dir.path());
    for (int s = 0; s < 3; ++s) {
      CombMap m = CertainMap(10, combmap::ObservationClass::kHoney);
      m.last_scan_id = s;
      m.time_days = s;
      runner.Process({s, combmap::MessageKey::kWholeScan}, {{"map", combmap::Packet::Make(m)}});
    }
    runner.EndOfStream();
  }
  CHECK(std::filesystem::file_size(dir.path() / "colony_counts.png") > 1000);
  CHECK(std::filesystem::file_size(dir.path() / "observations_per_cell.png") > 1000);
  auto rows = combmap::map::ReadColonyCounts(dir.path() / "colony_counts.csv");
  REQUIRE(rows.size() == 3);
  CHECK(rows[2].now.time_days == 2);
  CHECK_FALSE(rows[2].forecast);
  combmap::testing::StageRunner resumed("map.counts", "{samples: 50, plot: false}", {}, dir.path());
  CHECK(resumed.stage().CheckpointedScan() == std::optional<std::int64_t>(2));
  resumed.stage().RestoreCheckpoint(1);
  // Restoring writes nothing (a resume can still be refused after it).
  CHECK(combmap::map::ReadColonyCounts(dir.path() / "colony_counts.csv").size() == 3);
  resumed.EndOfStream();
  CHECK(combmap::map::ReadColonyCounts(dir.path() / "colony_counts.csv").size() == 2);
  // The histogram of the latest map is kept through the resume.
  std::ifstream histogram(dir.path() / "observations_per_cell.csv");
  const std::string text((std::istreambuf_iterator<char>(histogram)), std::istreambuf_iterator<char>());
  CHECK(text == "observations,cells\n0,0\n1,4\n2,3\n3,3\n");
}
