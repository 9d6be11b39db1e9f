// Map files: round trip, atomic replacement, and clear errors for foreign, truncated or newer files.
#include <doctest/doctest.h>

#include <cmath>
#include <fstream>
#include <limits>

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
    c.detector_observations = i / 2;
    c.matched_distances = 2;
    c.matched_distance_mean = 0.12;
    c.matched_distance_m2 = 0.003;
    c.measured_positions_mm = {{1.f, 2.f}, {1.1f, 2.1f}};
    m.cells.push_back(c);
  }
  m.edges = {{5, 6}, {6, 7}};
  return m;
}
std::string FileBytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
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
    CHECK(a.detector_observations == b.detector_observations);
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
  const std::string bytes = FileBytes(file);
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
  auto more_of_the_detector = SampleMap(5);
  more_of_the_detector.cells[2].detector_observations = more_of_the_detector.cells[2].observations + 1;
  combmap::WriteMapFile(file, more_of_the_detector);
  CHECK_THROWS_WITH_AS(combmap::ReadMapFile(file), doctest::Contains("detector observations = 4 is not within 0..observations (3)"),
                       MapFileError);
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

TEST_CASE("a snapshot that does not exist is an error naming it, never the latest map instead") {
  combmap::testing::TempDir dir;
  combmap::WriteMapFile(dir.path() / "latest.cmap", SampleMap(3, 1.0));
  combmap::WriteMapFile(dir.path() / "scan_000004.cmap", SampleMap(3, 1.0));
  CHECK(combmap::FindMapSnapshot(dir.path() / "scan_000004.cmap") == dir.path() / "scan_000004.cmap");
  CHECK_THROWS_WITH_AS(combmap::FindMapSnapshot(dir.path() / "scan_000003.cmap"),
                       doctest::Contains("scan_000003.cmap' does not exist"), MapFileError);
  CHECK_THROWS_WITH_AS(combmap::FindMapSnapshot(dir.path() / "scan_000003.cmap", 5.0),
                       doctest::Contains("scan_000003.cmap' does not exist"), MapFileError);
}

TEST_CASE("a cell with an empty belief writes and reads back (no copy from a null pointer)") {
  combmap::testing::TempDir dir;
  CombMap m = SampleMap(2);
  m.cells[0].belief.state_probabilities.resize(0);
  m.cells[1].measured_positions_mm.clear();
  combmap::WriteMapFile(dir.path() / "m.cmap", m);
  const CombMap r = combmap::ReadMapFile(dir.path() / "m.cmap");
  REQUIRE(r.cells.size() == 2);
  CHECK(r.cells[0].belief.state_probabilities.size() == 0);
  CHECK(r.cells[1].measured_positions_mm.empty());
  CHECK(r.cells[1].belief.state_probabilities.size() == 3);
}

TEST_CASE("every flipped byte of a map file is refused naming a byte offset (CRC-32 per section)") {
  combmap::testing::TempDir dir;
  const auto file = dir.path() / "m.cmap";
  combmap::WriteMapFile(file, SampleMap(6));
  const std::string bytes = FileBytes(file);
  // 30 positions spread over the header, the state names, the cells and the edges.
  int refused = 0;
  for (int k = 0; k < 30; ++k) {
    const std::size_t at = 8 + (bytes.size() - 12) * k / 30;
    std::string flipped = bytes;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x5A);
    INFO("byte " << at);
    try {
      combmap::ParseMapFile(flipped, "m.cmap");
    } catch (const MapFileError& e) {
      ++refused;
      CHECK(std::string(e.what()).find("(at byte ") != std::string::npos);
    }
  }
  CHECK(refused == 30);
  std::string in_cells = bytes;
  in_cells[bytes.size() / 2] ^= 1;
  CHECK_THROWS_WITH_AS(combmap::ParseMapFile(in_cells, "m.cmap"), doctest::Contains("cells (bytes "), MapFileError);
  CHECK_THROWS_WITH_AS(combmap::ParseMapFile(in_cells, "m.cmap"), doctest::Contains("the file is corrupt"), MapFileError);
}

TEST_CASE("a NaN or infinite position, probability or time is refused naming the field and its offset") {
  CombMap nan_position = SampleMap(4);
  nan_position.cells[2].position_mm.x() = std::nan("");
  CHECK_THROWS_WITH_AS(combmap::ParseMapFile(combmap::MapFileBytes(nan_position), "m.cmap"),
                       doctest::Contains("cell x_mm = nan is not finite (at byte "), MapFileError);
  CombMap inf_belief = SampleMap(4);
  inf_belief.cells[1].belief.state_probabilities[2] = std::numeric_limits<float>::infinity();
  CHECK_THROWS_WITH_AS(combmap::ParseMapFile(combmap::MapFileBytes(inf_belief), "m.cmap"),
                       doctest::Contains("belief = inf is not finite"), MapFileError);
  CombMap nan_time = SampleMap(1);
  nan_time.time_days = std::nan("");
  CHECK_THROWS_WITH_AS(combmap::ParseMapFile(combmap::MapFileBytes(nan_time), "m.cmap"),
                       doctest::Contains("time_days = nan is not finite (at byte 20)"), MapFileError);
}
