// The map's algorithm on a synthetic comb with known truth (map_test_world.hpp).
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <algorithm>
#include <set>

#include "combmap/map_io.hpp"
#include "combmap/testing/stage_runner.hpp"
#include "map_builder.hpp"
#include "map_test_world.hpp"

using combmap::CombMap;
using combmap::ObservationClass;
using combmap::map::MapBuilder;
using combmap::map::MapOptions;
using combmap::map::testing::MatchToTruth;
using combmap::map::testing::World;

namespace {

MapOptions TestOptions() {
  MapOptions o;
  o.initial_scans = 3;
  o.filter.deployment_noise = 0;
  return o;
}

void RunScans(MapBuilder& b, World& w, int first, int count) {
  for (int s = first; s < first + count; ++s) {
    for (const auto& t : w.Scan(s, s * 0.5)) b.AddTile(t);
    b.EndScan(s, s * 0.5);
  }
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

TEST_CASE("the initial map holds every cell in view once, where it is") {
  World w;
  w.odometry_error_mm = 2.0;
  MapBuilder b(TestOptions());
  for (int s = 0; s < 2; ++s) {
    for (const auto& t : w.Scan(s, s * 0.5)) CHECK(b.AddTile(t).buffered);
    CHECK(b.EndScan(s, s * 0.5).empty());
    CHECK_FALSE(b.initialised());
  }
  for (const auto& t : w.Scan(2, 1.0)) b.AddTile(t);
  const auto positions = b.EndScan(2, 1.0);
  REQUIRE(b.initialised());
  CHECK(positions.size() == 27);  // every buffered tile gets its registered position
  const auto in_view = w.CellsInView();
  const auto m = MatchToTruth(w, b.map());
  int found = 0;
  for (int t : in_view) found += m.map_cell_of_true[t] >= 0;
  CHECK(found >= 0.99 * in_view.size());
  const auto spurious = std::count(m.true_of_map_cell.begin(), m.true_of_map_cell.end(), -1);
  CHECK(spurious <= 0.01 * b.map().cells.size());
  CHECK(Median(m.errors_mm) < 0.1);
  CHECK(b.map().scans == 3);
  CHECK(b.map().last_scan_id == 2);
}

TEST_CASE("later scans register to the map and update cells instead of adding new ones") {
  World w;
  w.odometry_error_mm = 2.0;
  MapBuilder b(TestOptions());
  RunScans(b, w, 0, 3);
  const std::size_t cells_after_initial = b.map().cells.size();
  std::set<std::int64_t> initial_ids;
  for (const auto& c : b.map().cells) initial_ids.insert(c.id);
  RunScans(b, w, 3, 4);
  const auto& d = b.diagnostics();
  CHECK(d.tiles_registered == 4 * 9);
  CHECK(d.tiles_rejected == 0);
  CHECK(d.detections_matched >= 0.97 * d.detections_registered);
  // Misses and border cells add a few cells at most; NMS settles duplicates.
  CHECK(b.map().cells.size() <= cells_after_initial * 1.02);
  int kept = 0;
  for (const auto& c : b.map().cells) kept += initial_ids.count(c.id);
  CHECK(kept >= 0.99 * cells_after_initial);  // ids are stable
  const auto m = MatchToTruth(w, b.map());
  CHECK(Median(m.errors_mm) < 0.1);
  // Cells seen in every scan have been observed about once per scan (more where tiles overlap).
  std::vector<double> obs;
  for (const auto& c : b.map().cells) obs.push_back(c.observations);
  CHECK(Median(obs) >= 7);
}

TEST_CASE("an unmatched detection becomes a new cell; overlapping cells are merged by NMS") {
  World w;
  w.odometry_error_mm = 1.0;
  w.miss_rate = 0;
  MapBuilder b(TestOptions());
  RunScans(b, w, 0, 3);
  const std::size_t before = b.map().cells.size();
  // A new cell appears between rows (say a wax change): one more detection in tile 4.
  auto tiles = w.Scan(3, 1.5);
  auto& t = tiles[4];
  const Eigen::Vector2d offset = t.odometry_position_mm - w.tile_centres_mm[4];
  t.centres_mm.push_back(Eigen::Vector2d(60.0 + 2.68, 40.0 + 1.55) + offset);
  t.radii_mm.push_back(1.0);
  t.descriptors.push_back(w.RandomUnit());
  t.probabilities.push_back(combmap::ClassProbabilities{0, 0, 0, 0, 0, 0, 1});
  for (const auto& tile : tiles) b.AddTile(tile);
  b.EndScan(3, 1.5);
  CHECK(b.diagnostics().cells_created >= static_cast<std::int64_t>(before) + 1);
  // A duplicate of an existing cell (same place, larger radius) is excluded by NMS.
  auto tiles2 = w.Scan(4, 2.0);
  const std::int64_t excluded_before = b.diagnostics().cells_excluded;
  auto& u = tiles2[4];
  u.centres_mm.push_back(u.centres_mm.front() + Eigen::Vector2d(0.3, 0));
  u.radii_mm.push_back(u.radii_mm.front());
  u.descriptors.push_back(w.RandomUnit());
  u.probabilities.push_back(u.probabilities.front());
  for (const auto& tile : tiles2) b.AddTile(tile);
  b.EndScan(4, 2.0);
  CHECK(b.diagnostics().cells_excluded > excluded_before);
}

TEST_CASE("an egg seen once is predicted as larva on day 5 and capped brood on day 10") {
  World w;
  w.odometry_error_mm = 1.0;
  const auto in_view = w.CellsInView();
  const int egg = in_view[in_view.size() / 2];
  const Eigen::Vector2d egg_centre = w.cells[egg].centre_mm;
  w.cells[egg].hidden = true;  // under a bee while the initial map is built
  MapBuilder b(TestOptions());
  RunScans(b, w, 0, 3);  // days 0, 0.5, 1
  // Day 1.2: the cell is seen, as an egg; afterwards it is never detected again.
  w.cells[egg].hidden = false;
  w.cells[egg].content = ObservationClass::kEgg;
  for (const auto& t : w.Scan(3, 1.2)) b.AddTile(t);
  b.EndScan(3, 1.2);
  w.cells[egg].hidden = true;
  auto egg_cell = [&](const CombMap& m) {
    const auto match = MatchToTruth(w, m);
    const combmap::Cell* best = nullptr;
    for (const auto& c : m.cells)
      if (!best || (c.position_mm - match.offset_mm - egg_centre).norm() < (best->position_mm - match.offset_mm - egg_centre).norm())
        best = &c;
    REQUIRE(best);
    CHECK((best->position_mm - match.offset_mm - egg_centre).norm() < 0.5);
    CHECK(best->observations == 1);
    return best;
  };
  CHECK(egg_cell(b.map())->summary.predicted_class == ObservationClass::kEgg);
  for (const auto& t : w.Scan(4, 5.2)) b.AddTile(t);
  b.EndScan(4, 5.2);
  CHECK(egg_cell(b.map())->summary.predicted_class == ObservationClass::kLarva);
  for (const auto& t : w.Scan(5, 10.2)) b.AddTile(t);
  b.EndScan(5, 10.2);
  CHECK(egg_cell(b.map())->summary.predicted_class == ObservationClass::kCappedBrood);
  CHECK(egg_cell(b.map())->last_observed_class == ObservationClass::kEgg);
}

TEST_CASE("neighbour edges join Delaunay neighbours closer than 1.5 diameters") {
  World w;
  w.odometry_error_mm = 1.0;
  MapBuilder b(TestOptions());
  RunScans(b, w, 0, 3);
  const CombMap& m = b.map();
  REQUIRE(!m.edges.empty());
  std::map<std::int64_t, const combmap::Cell*> by_id;
  std::map<std::int64_t, int> degree;
  for (const auto& c : m.cells) by_id[c.id] = &c;
  for (const auto& [a, b2] : m.edges) {
    CHECK(a < b2);
    const double d = (by_id.at(a)->position_mm - by_id.at(b2)->position_mm).norm();
    CHECK(d < 1.5 * (by_id.at(a)->radius_mm + by_id.at(b2)->radius_mm));
    ++degree[a];
    ++degree[b2];
  }
  std::vector<double> degrees;
  for (auto& [id, n] : degree) degrees.push_back(n);
  CHECK(Median(degrees) == 6);  // hexagonal lattice
}

TEST_CASE("a map restored from its file continues exactly as an uninterrupted one") {
  World w1, w2;  // same seed: identical scans
  w1.odometry_error_mm = w2.odometry_error_mm = 2.0;
  MapBuilder straight(TestOptions());
  RunScans(straight, w1, 0, 6);

  MapBuilder first(TestOptions());
  RunScans(first, w2, 0, 4);
  combmap::testing::TempDir dir;
  combmap::WriteMapFile(dir.path() / "m.cmap", first.map());
  MapBuilder resumed(TestOptions());
  resumed.Restore(combmap::ReadMapFile(dir.path() / "m.cmap"), first.diagnostics());
  RunScans(resumed, w2, 4, 2);

  const CombMap& a = straight.map();
  const CombMap& b2 = resumed.map();
  REQUIRE(a.cells.size() == b2.cells.size());
  for (std::size_t i = 0; i < a.cells.size(); ++i) {
    CHECK(a.cells[i].id == b2.cells[i].id);
    CHECK(a.cells[i].position_mm == b2.cells[i].position_mm);
    CHECK(a.cells[i].belief.state_probabilities == b2.cells[i].belief.state_probabilities);
    CHECK(a.cells[i].observations == b2.cells[i].observations);
  }
  CHECK(a.edges == b2.edges);
}

TEST_CASE("inconsistent tiles are rejected with the tile named") {
  World w;
  MapBuilder b(TestOptions());
  auto tiles = w.Scan(0, 0);
  tiles[2].descriptors.pop_back();
  CHECK_THROWS_WITH_AS(b.AddTile(tiles[2]), doctest::Contains("scan 0 tile 2"), std::invalid_argument);
}
