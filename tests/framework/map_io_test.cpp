// Map files: round trip, atomic replacement, and clear errors for foreign, truncated or newer files.
#include <doctest/doctest.h>

#include <fstream>

#include "combmap/map_io.hpp"
#include "combmap/testing/stage_runner.hpp"

using combmap::CombMap;
using combmap::MapFileError;

namespace {
CombMap SampleMap(int cells, double time_days = 3.5) {
  CombMap m;
  m.side = 1;
  m.time_days = time_days;
  m.scans = 7;
  m.last_scan_id = 13;
  m.next_cell_id = cells + 5;
  m.state_names = {"egg_1", "egg_2", "empty"};
  for (int i = 0; i < cells; ++i) {
    combmap::Cell c;
    c.id = i + 5;
    c.position_mm = {i * 5.37, 2.0 + i};
    c.position_covariance_mm2 << 0.01, 0.002, 0.002, 0.02;
    c.radius_mm = 2.4;
    c.descriptor[i % 64] = 1;
    c.belief.state_probabilities = Eigen::VectorXf::Constant(3, 1.0f / 3);
    c.belief.last_predicted_days = 3;
    c.summary = {combmap::ObservationClass::kLarva, 0.7f, 1.1f};
    c.class_probabilities[1] = 0.7f;
    c.first_observed_days = 0.5;
    c.last_observed_days = 3.0;
    c.last_seen_scan = 12;
    c.last_observed_class = combmap::ObservationClass::kEgg;
    c.observations = i + 1;
    c.matched_distances = 2;
    c.matched_distance_mean = 0.12;
    c.matched_distance_m2 = 0.003;
    c.measured_positions_mm = {{1.f, 2.f}, {1.1f, 2.1f}};
    m.cells.push_back(c);
  }
  m.edges = {{5, 6}, {6, 7}};
  return m;
}
}  // namespace

TEST_CASE("a map file reads back exactly what was written") {
  combmap::testing::TempDir dir;
  const CombMap m = SampleMap(20);
  combmap::WriteMapFile(dir.path() / "sub" / "m.cmap", m);
  const CombMap r = combmap::ReadMapFile(dir.path() / "sub" / "m.cmap");
  CHECK(r.side == 1);
  CHECK(r.time_days == 3.5);
  CHECK(r.last_scan_id == 13);
  CHECK(r.state_names == m.state_names);
  REQUIRE(r.cells.size() == 20);
  for (std::size_t i = 0; i < 20; ++i) {
    const auto &a = m.cells[i], &b = r.cells[i];
    CHECK(a.id == b.id);
    CHECK(a.position_mm == b.position_mm);
    CHECK(a.position_covariance_mm2 == b.position_covariance_mm2);
    CHECK(a.descriptor == b.descriptor);
    CHECK(a.belief.state_probabilities == b.belief.state_probabilities);
    CHECK(a.summary.predicted_class == b.summary.predicted_class);
    CHECK(a.class_probabilities == b.class_probabilities);
    CHECK(a.last_observed_class == b.last_observed_class);
    CHECK(a.measured_positions_mm == b.measured_positions_mm);
    CHECK(a.matched_distance_m2 == b.matched_distance_m2);
  }
  CHECK(r.edges == m.edges);
  CHECK_FALSE(std::filesystem::exists(dir.path() / "sub" / "m.cmap.tmp"));
}

TEST_CASE("foreign, truncated and newer files are refused with the path and the reason") {
  combmap::testing::TempDir dir;
  const auto file = dir.path() / "m.cmap";
  combmap::WriteMapFile(file, SampleMap(5));
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  auto write = [&](const std::string& b) { std::ofstream(file, std::ios::binary | std::ios::trunc) << b; };
  write(bytes.substr(0, bytes.size() / 2));
  CHECK_THROWS_WITH_AS(combmap::ReadMapFile(file), doctest::Contains("truncated while reading"), MapFileError);
  write("P5\n1920 1080\n255\n" + std::string(100, '\0'));
  CHECK_THROWS_WITH_AS(combmap::ReadMapFile(file), doctest::Contains("not a combmap map file"), MapFileError);
  std::string newer = bytes;
  newer[8] = 99;
  write(newer);
  CHECK_THROWS_WITH_AS(combmap::ReadMapFile(file), doctest::Contains("version 99 is not supported"), MapFileError);
  CHECK_THROWS_WITH_AS(combmap::ReadMapFile(dir.path() / "none.cmap"), doctest::Contains("none.cmap"), MapFileError);
}

TEST_CASE("rewriting a map replaces it whole; the history finds the map of a given day") {
  combmap::testing::TempDir dir;
  combmap::WriteMapFile(dir.path() / "latest.cmap", SampleMap(3, 1.0));
  combmap::WriteMapFile(dir.path() / "latest.cmap", SampleMap(9, 2.0));
  CHECK(combmap::ReadMapFile(dir.path() / "latest.cmap").cells.size() == 9);
  combmap::WriteMapFile(dir.path() / "scan_000004.cmap", SampleMap(3, 1.0));
  combmap::WriteMapFile(dir.path() / "scan_000006.cmap", SampleMap(4, 1.5));
  combmap::WriteMapFile(dir.path() / "scan_000008.cmap", SampleMap(5, 2.0));
  CHECK(combmap::FindMapSnapshot(dir.path()) == dir.path() / "latest.cmap");
  CHECK(combmap::FindMapSnapshot(dir.path(), 1.7) == dir.path() / "scan_000006.cmap");
  CHECK(combmap::FindMapSnapshot(dir.path(), 9.0) == dir.path() / "scan_000008.cmap");
  CHECK_THROWS_WITH_AS(combmap::FindMapSnapshot(dir.path(), 0.5), doctest::Contains("no map at or before day 0.5"),
                       MapFileError);
}
