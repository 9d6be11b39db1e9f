// The map's algorithm on a synthetic comb with known truth (map_test_world.hpp).
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <memory>
#include <random>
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

// Scan s with every tile and detection moved by `shift_mm` on top of the world's own offset (a
// 2023-size scan offset); without descriptors if asked.
void AddShiftedScan(MapBuilder& b, World& w, int s, const Eigen::Vector2d& shift_mm, bool drop_descriptors = false) {
  for (auto t : w.Scan(s, s * 0.5)) {
    t.odometry_position_mm += shift_mm;
    for (auto& c : t.centres_mm) c += shift_mm;
    if (drop_descriptors) t.descriptors.clear();
    b.AddTile(t);
  }
  b.EndScan(s, s * 0.5);
}

// The map against the world: coverage of the cells in view, spurious share, median error.
struct MapScore {
  double coverage, spurious_share, median_error_mm;
};
MapScore Score(const World& w, const CombMap& map) {
  const auto m = MatchToTruth(w, map);
  const auto in_view = w.CellsInView();
  int found = 0;
  for (int t : in_view) found += m.map_cell_of_true[t] >= 0;
  const auto spurious = std::count(m.true_of_map_cell.begin(), m.true_of_map_cell.end(), -1);
  return {double(found) / in_view.size(), double(spurious) / map.cells.size(), Median(m.errors_mm)};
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
  t.by_detector.push_back(true);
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
  u.by_detector.push_back(true);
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

TEST_CASE("a tile whose registration fails is rejected and counted; nothing of it enters the map") {
  // Tile 4 of scan 3 brings descriptors of cells the map has never seen (another comb, a bad
  // frame): the visual criterion finds no hypothesis under rejection_threshold.
  auto run = [](bool with_bad_tile, std::vector<combmap::map::TileOutcome>* outcomes) {
    World w;
    w.odometry_error_mm = 1.0;
    auto b = std::make_unique<MapBuilder>(TestOptions());
    RunScans(*b, w, 0, 3);
    auto tiles = w.Scan(3, 1.5);
    World stranger;
    stranger.rng.seed(99);
    for (auto& d : tiles[4].descriptors) d = stranger.RandomUnit();
    for (const auto& t : tiles)
      if (with_bad_tile || t.key.tile != 4) b->AddTile(t);
    *outcomes = b->EndScan(3, 1.5);
    return std::make_pair(std::move(b), static_cast<std::int64_t>(tiles[4].size()));
  };
  std::vector<combmap::map::TileOutcome> outcomes, outcomes_without;
  const auto [b, bad_detections] = run(true, &outcomes);
  int rejected = 0;
  for (const auto& o : outcomes) {
    if (!o.rejected) continue;
    ++rejected;
    CHECK(o.key.tile == 4);
    CHECK_FALSE(o.registered);
  }
  CHECK(rejected == 1);
  const auto& d = b->diagnostics();
  CHECK(d.tiles_rejected == 1);
  CHECK(d.tiles_registered == 8);
  CHECK(bad_detections > 20);
  CHECK(d.detections_rejected == bad_detections);
  // The map is the one the scan would have made without that tile.
  const auto [without, unused] = run(false, &outcomes_without);
  (void)unused;
  CHECK(b->map().cells.size() == without->map().cells.size());
}

TEST_CASE("scans whose odometry is off by more than a cell (the 2023 gantry) still land on their cells") {
  // Later scans off by 6.6-7.3 mm, twice G_threshold: the scan offset votes put every scan
  // back; without them (the thesis's per-tile search) those scans miss their cells.
  const std::vector<Eigen::Vector2d> extra = {{6.2, -3.1}, {-5.5, 4.0}, {7.0, 2.0}};
  auto run = [&](double search_mm) {
    World w;
    w.odometry_error_mm = 1.0;
    MapOptions o = TestOptions();
    o.scan_offset_search_mm = search_mm;
    MapBuilder b(o);
    RunScans(b, w, 0, 3);
    for (int s = 3; s < 6; ++s) AddShiftedScan(b, w, s, extra[s - 3]);
    struct Result {
      MapScore score;
      double matched_share;
    };
    const auto& d = b.diagnostics();
    return Result{Score(w, b.map()), double(d.detections_matched) / std::max<std::int64_t>(1, d.detections_registered)};
  };
  const auto voted = run(12.0);
  CHECK(voted.score.coverage >= 0.99);
  CHECK(voted.score.spurious_share <= 0.02);
  CHECK(voted.score.median_error_mm < 0.1);
  CHECK(voted.matched_share >= 0.97);
  const auto per_tile = run(0.0);
  INFO("per tile: coverage ", per_tile.score.coverage, " spurious ", per_tile.score.spurious_share, " matched ",
       per_tile.matched_share);
  CHECK(per_tile.matched_share < 0.5);  // what the votes are for
}

TEST_CASE("a detection that later views do not repeat leaves the map; confirmed cells stay undetected") {
  World w;
  w.odometry_error_mm = 1.0;
  w.miss_rate = 0;
  MapOptions o = TestOptions();
  o.confirm_views = 3;  // the ghost lies in one tile a scan
  o.min_detection_rate = 0.5;
  o.recheck_confirmed = false;  // a detector of open cells: the capped cell below is never detected again
  MapBuilder b(o);
  RunScans(b, w, 0, 3);
  for (const auto& c : b.map().cells) CHECK((c.confirmed || c.views < 3));
  // Scan 3: one false detection between three cells of the middle tile, never seen again.
  auto tiles = w.Scan(3, 1.5);
  const Eigen::Vector2d offset = tiles[4].odometry_position_mm - w.tile_centres_mm[4];
  const Eigen::Vector2d ghost(61.755, 38.75);  // the centre of a triangle of cells, 3.1 mm from each
  tiles[4].centres_mm.push_back(ghost + offset);
  tiles[4].radii_mm.push_back(1.2);
  tiles[4].by_detector.push_back(true);
  tiles[4].descriptors.push_back(w.RandomUnit());
  tiles[4].probabilities.push_back(combmap::ClassProbabilities{0, 0, 0, 0, 0, 0, 1});
  for (const auto& t : tiles) b.AddTile(t);
  b.EndScan(3, 1.5);
  auto ghost_cells = [&] {
    const auto m = MatchToTruth(w, b.map());
    int n = 0;
    for (const auto& c : b.map().cells) n += (c.position_mm - m.offset_mm - ghost).norm() < 1.0;
    return n;
  };
  REQUIRE(ghost_cells() == 1);
  // A real cell, confirmed by now, that is capped from here on: never detected again.
  const auto in_view = w.CellsInView();
  const int capped = in_view[in_view.size() / 3];
  w.cells[capped].hidden = true;
  RunScans(b, w, 4, 3);
  CHECK(ghost_cells() == 0);
  CHECK(b.diagnostics().cells_unconfirmed >= 1);
  const auto m = MatchToTruth(w, b.map());
  CHECK(m.map_cell_of_true[capped] >= 0);
}

// Issue 14's week (docs/map.md, "Confirming cells"): phantoms one cell spacing from true cells, on
// the simulator's unbuilt wax (one-cell-wide strips along its dislocations). lattice.complete
// proposes such a site now and then (the strip's sides are its neighbours' walls), and the detector
// fires on some in their first views; a capped patch whose faint walls show is proposed in most
// views. Before session 12 a proposal counted as a detection and a cell judged once stayed for
// good, so the strips' sites that noise let through in 30 % of their first views stayed.
TEST_CASE("strips of unbuilt wax that noise lets through now and then leave the map; a capped patch the lattice finds in most views stays") {
  constexpr double kLatticeStripRate = 0.25;  // strip A: proposed by the lattice in a quarter of its views
  constexpr double kEarlyDetectorRate = 0.5;  // strip B: the detector fires in half its views of scans 0-5, never after
  constexpr double kCappedRate = 0.85;        // the capped patch: proposed by the lattice in most views
  struct Result {
    int lattice_strip = 0, detector_strip = 0;  // confirmed map cells on a site of strip A, B
    int capped = 0, capped_mapped = 0;          // capped cells, those mapped and confirmed
  };
  auto run = [&](double lattice_min_detection_rate, bool recheck_confirmed) {
    World w;
    w.odometry_error_mm = 1.0;
    // Two rows of sites with no cell, across the middle and the bottom row of tiles.
    const double row_mm = 5.37 * std::sqrt(3.0) / 2;
    auto in_row = [&](const Eigen::Vector2d& c, int row, double x0, double x1) {
      return std::abs(c.y() - row * row_mm) < 0.1 && c.x() > x0 && c.x() < x1;
    };
    struct Site {
      Eigen::Vector2d centre_mm;
      bool lattice;  // strip A (else B)
      combmap::Descriptor descriptor;
    };
    std::vector<Site> strips;
    std::vector<combmap::map::testing::TrueCell> built;
    for (const auto& c : w.cells) {
      if (in_row(c.centre_mm, 8, 30, 90) || in_row(c.centre_mm, 12, 20, 70))
        strips.push_back({c.centre_mm, in_row(c.centre_mm, 8, 30, 90), w.RandomUnit()});
      else
        built.push_back(c);
    }
    w.cells = built;
    Result r;
    for (auto& c : w.cells)
      if ((c.centre_mm - Eigen::Vector2d(95, 62)).norm() < 9) {
        c.lattice_only_rate = kCappedRate;
        c.content = ObservationClass::kCappedBrood;
        ++r.capped;
      }
    MapOptions o = TestOptions();
    o.lattice_min_detection_rate = lattice_min_detection_rate;
    o.recheck_confirmed = recheck_confirmed;
    MapBuilder b(o);
    std::mt19937_64 noise(11);
    std::uniform_real_distribution<double> unit(0, 1);
    for (int s = 0; s < 20; ++s) {
      auto tiles = w.Scan(s, s * 0.5);
      for (std::size_t j = 0; j < tiles.size(); ++j) {
        auto& t = tiles[j];
        const Eigen::Vector2d error = t.odometry_position_mm - w.tile_centres_mm[j];
        for (const Site& site : strips) {
          const Eigen::Vector2d d = (site.centre_mm - w.tile_centres_mm[j]).cwiseAbs();
          if (d.x() > t.footprint_mm.x() / 2 - 2.4 || d.y() > t.footprint_mm.y() / 2 - 2.4) continue;
          const double rate = site.lattice ? kLatticeStripRate : (s < 6 ? kEarlyDetectorRate : 0);
          if (unit(noise) >= rate) continue;
          t.centres_mm.push_back(site.centre_mm + error);
          t.radii_mm.push_back(2.4);
          t.by_detector.push_back(!site.lattice);
          t.descriptors.push_back(site.descriptor);
          t.probabilities.push_back(combmap::ClassProbabilities{0, 0, 0, 1, 0, 0, 0});
        }
        b.AddTile(t);
      }
      b.EndScan(s, s * 0.5);
    }
    const auto m = MatchToTruth(w, b.map());
    for (const auto& c : b.map().cells)
      for (const Site& site : strips)
        if (c.confirmed && (c.position_mm - m.offset_mm - site.centre_mm).norm() < 1.3) ++(site.lattice ? r.lattice_strip : r.detector_strip);
    for (std::size_t t = 0; t < w.cells.size(); ++t)
      r.capped_mapped += w.cells[t].lattice_only_rate > 0 && m.map_cell_of_true[t] >= 0 &&
                         b.map().cells[m.map_cell_of_true[t]].confirmed;
    return r;
  };
  const Result before = run(0, false);
  const Result lattice_bar = run(0.7, false);
  const Result both = run(0.7, true);
  MESSAGE("confirmed on strip A (lattice) / B (detector early): before ", before.lattice_strip, " / ", before.detector_strip,
          "; lattice_min_detection_rate 0.7: ", lattice_bar.lattice_strip, " / ", lattice_bar.detector_strip,
          "; and recheck_confirmed: ", both.lattice_strip, " / ", both.detector_strip, "; capped cells mapped ", both.capped_mapped,
          " of ", both.capped, " (before: ", before.capped_mapped, ")");
  REQUIRE(both.capped >= 10);
  CHECK(before.lattice_strip >= 3);   // what the rules are for
  CHECK(before.detector_strip >= 3);
  CHECK(lattice_bar.lattice_strip == 0);
  CHECK(lattice_bar.detector_strip >= 3);  // found by the detector in 30 % of their first views
  CHECK(both.lattice_strip == 0);
  CHECK(both.detector_strip == 0);
  CHECK(lattice_bar.capped_mapped == lattice_bar.capped);
  CHECK(before.capped_mapped == before.capped);
  // Measured: 9 of 10. Judged again after every scan, a cell the lattice alone finds in 85 % of its
  // views can dip below 70 % while it has few views; it leaves and comes back as a new cell, still
  // tentative at the end here (1-2 views a scan; ~9 in the week). The price of recheck_confirmed.
  CHECK(both.capped_mapped >= 0.9 * both.capped);
}

TEST_CASE("with tile images, scan offsets come from the images and scans off by more than a cell land on their cells") {
  // Every scan after the first is off by 6-7 mm and the detections carry no descriptors; the
  // offsets come from correlating each tile's image with the previous scan's.
  const std::vector<Eigen::Vector2d> extra = {{6.2, -3.1}, {-5.5, 4.0}, {7.0, 2.0}};
  struct Result {
    MapScore score;
    bool from_images;
  };
  auto run = [&](bool images, double tile_noise_mm) {
    World w;
    w.odometry_error_mm = 0.5;
    w.tile_noise_mm = tile_noise_mm;
    w.footprint_mm = {80, 50};
    w.thumbnails = images;
    MapOptions o = TestOptions();
    o.initial_criterion = o.update_criterion = "spatial";
    o.scan_offset_search_mm = 9;
    MapBuilder b(o);
    for (int s = 0; s < 7; ++s)
      AddShiftedScan(b, w, s, s == 0 ? Eigen::Vector2d::Zero() : extra[(s - 1) % 3], /*drop_descriptors=*/true);
    return Result{Score(w, b.map()), b.last_scan_offset().from_images};
  };
  const Result with_images = run(true, 0.5);
  CHECK(with_images.from_images);
  CHECK(with_images.score.coverage >= 0.99);
  CHECK(with_images.score.spurious_share <= 0.01);
  CHECK(with_images.score.median_error_mm < 0.2);  // 0.5 mm of tile noise, spatial criterion
  const Result without = run(false, 0.5);
  CHECK_FALSE(without.from_images);  // detection votes then (this small comb's edges settle them)
}

namespace {
// The world's scans with each detection's classes kept only in the tile whose centre is nearest
// it (what classify.xresnet's views: central leaves), the others all zero (not classified).
void RunCentrallyClassifiedScans(MapBuilder& b, World& w, int first, int count) {
  for (int s = first; s < first + count; ++s) {
    auto tiles = w.Scan(s, s * 0.5);
    for (std::size_t j = 0; j < tiles.size(); ++j) {
      for (std::size_t i = 0; i < tiles[j].size(); ++i) {
        const Eigen::Vector2d p = tiles[j].centres_mm[i];
        std::size_t nearest = 0;
        for (std::size_t k = 1; k < w.tile_centres_mm.size(); ++k)
          if ((p - w.tile_centres_mm[k]).norm() < (p - w.tile_centres_mm[nearest]).norm()) nearest = k;
        if (nearest != j) tiles[j].probabilities[i] = {};
      }
      b.AddTile(tiles[j]);
    }
    b.EndScan(s, s * 0.5);
  }
}
}  // namespace

TEST_CASE("a cell classified in one view of each scan (the rest left unclassified) gets its class") {
  World all_views, one_view;
  for (World* w : {&all_views, &one_view})
    for (std::size_t i = 0; i < w->cells.size(); ++i)  // stores: their class holds over the scans
      w->cells[i].content = std::array{ObservationClass::kHoney, ObservationClass::kPollen, ObservationClass::kOther}[i % 3];
  MapBuilder a(TestOptions()), b(TestOptions());
  RunScans(a, all_views, 0, 5);
  RunCentrallyClassifiedScans(b, one_view, 0, 5);
  for (const auto* m : {&a.map(), &b.map()}) {
    const auto match = MatchToTruth(one_view, *m);
    int scored = 0, right = 0;
    for (int t : one_view.CellsInView()) {
      const int c = match.map_cell_of_true[t];
      if (c < 0) continue;
      ++scored;
      right += m->cells[c].summary.predicted_class == one_view.cells[t].content;
    }
    CAPTURE(m == &a.map() ? "all views" : "one view a scan");
    REQUIRE(scored > 200);
    CHECK(right == scored);
  }
}

TEST_CASE("all-zero class probabilities are no observation: the map of tiles without classes") {
  World zeroed, without;
  MapBuilder a(TestOptions()), b(TestOptions());
  for (int s = 0; s < 5; ++s) {
    for (auto t : zeroed.Scan(s, s * 0.5)) {
      std::fill(t.probabilities.begin(), t.probabilities.end(), combmap::ClassProbabilities{});
      a.AddTile(t);
    }
    for (auto t : without.Scan(s, s * 0.5)) {
      t.probabilities.clear();
      b.AddTile(t);
    }
    a.EndScan(s, s * 0.5);
    b.EndScan(s, s * 0.5);
  }
  REQUIRE(a.map().cells.size() == b.map().cells.size());
  REQUIRE(a.map().cells.size() > 200);
  for (std::size_t i = 0; i < a.map().cells.size(); ++i) {
    CHECK(a.map().cells[i].class_probabilities == b.map().cells[i].class_probabilities);
    CHECK(a.map().cells[i].last_observed_class == b.map().cells[i].last_observed_class);
  }
}
