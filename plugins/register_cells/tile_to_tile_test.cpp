// register_cells.tile_to_tile on simulated tiles: neighbour and temporal pairs, their
// translations against the simulator's true positions, correspondences against its cell ids.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <random>

#include "combmap/sim/simulator.hpp"
#include "combmap/sim/small_world.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/true_detections.hpp"
#include "tile_to_tile.hpp"

using combmap::CellDescriptors;
using combmap::Correspondences;
using combmap::Detections;
using combmap::Packet;
using combmap::Tile;
using combmap::testing::StageRunner;
using combmap::testing::TrueDetections;

namespace {

combmap::sim::SimulatorOptions SmallWorld() {
  combmap::sim::SimulatorOptions o = combmap::sim::SmallWorld({150, 80, 250, 140});
  // Scan offsets up to 2.5 mm: a temporal pair (two offsets) stays within g_threshold_mm 5.7.
  o.odometry.odometry_profile = "custom";
  o.odometry.odometry_offset_sigma_mm = 1.5;
  o.odometry.odometry_offset_max_mm = 2.5;
  o.odometry.odometry_tile_noise_mm = 0.6;
  return o;
}

// Descriptors that identify the cell (seeded by its id) with per-view noise: the registration,
// not the descriptor net, is under test here.
CellDescriptors IdDescriptors(const Tile& tile, const Detections& d, std::uint64_t view_seed) {
  CellDescriptors out;
  out.key = tile.key();
  std::mt19937_64 view(view_seed);
  for (const auto& det : d.cells) {
    std::int64_t id = -1;
    for (const auto& c : tile.ground_truth->cells)
      if ((c.centre_px - det.centre_px).norm() < 1e-9) id = c.cell_id;
    std::mt19937_64 cell(static_cast<std::uint64_t>(id) * 7919 + 1);
    std::normal_distribution<float> n;
    combmap::Descriptor x;
    float s = 0;
    for (float& v : x) {
      v = n(cell) + 0.3f * n(view);
      s += v * v;
    }
    for (float& v : x) v /= std::sqrt(s);
    out.descriptors.push_back(x);
  }
  return out;
}

std::int64_t CellIdAt(const Tile& tile, const Eigen::Vector2d& centre_px) {
  for (const auto& c : tile.ground_truth->cells)
    if ((c.centre_px - centre_px).norm() < 1e-9) return c.cell_id;
  return -1;
}

// The translation that puts the moving tile's odometry-placed cells onto the fixed tile's.
Eigen::Vector2d TrueTranslation(const Tile& moving, const Tile& fixed) {
  return (fixed.camera_position_mm - fixed.ground_truth->true_camera_position_mm) -
         (moving.camera_position_mm - moving.ground_truth->true_camera_position_mm);
}

struct World {
  Tile a0, a1, b0;  // scan A tiles 0 and 1 (row neighbours), scan B (next of side 0) tile 0
  World() {
    const combmap::sim::HiveSimulator sim(SmallWorld());
    const auto plans = sim.PlanScans();
    const combmap::sim::ScanPlan* first = nullptr;
    const combmap::sim::ScanPlan* second = nullptr;
    for (const auto& p : plans) {
      if (p.side != 0) continue;
      (first ? second : first) = &p;
      if (second) break;
    }
    REQUIRE(second != nullptr);
    a0 = sim.RenderTile(*first, 0);
    a1 = sim.RenderTile(*first, 1);
    b0 = sim.RenderTile(*second, 0);
  }
};

const World& TheWorld() {
  static const World w;
  return w;
}

std::map<std::string, Packet> InputsOf(const Tile& t, std::uint64_t view_seed, bool descriptors = true) {
  const auto d = TrueDetections(t);
  std::map<std::string, Packet> in = {{"tile", Packet::Make(t)}, {"detections", Packet::Make(d)}};
  if (descriptors) in["descriptors"] = Packet::Make(IdDescriptors(t, d, view_seed));
  return in;
}

void CheckPair(const Correspondences& c, const Tile& moving, const Tile& fixed) {
  CHECK(c.moving == moving.key());
  CHECK(c.fixed == fixed.key());
  CHECK_FALSE(c.rejected);
  CHECK((c.translation_mm - TrueTranslation(moving, fixed)).norm() < 1e-6);
  const auto dm = TrueDetections(moving), df = TrueDetections(fixed);
  REQUIRE(c.pairs.size() > 10);
  int correct = 0;
  for (const auto& p : c.pairs)
    correct += CellIdAt(moving, dm.cells[p.moving_index].centre_px) == CellIdAt(fixed, df.cells[p.fixed_id].centre_px);
  CHECK(correct == static_cast<int>(c.pairs.size()));
}

}  // namespace

TEST_CASE("tile_to_tile registers row neighbours and the same tile of the next scan, correctly") {
  const World& w = TheWorld();
  REQUIRE(w.a0.grid_row == w.a1.grid_row);
  REQUIRE(std::abs(w.a0.grid_col - w.a1.grid_col) == 1);
  for (const char* criterion : {"spatial", "visual"}) {
    CAPTURE(criterion);
    StageRunner r("register_cells.tile_to_tile", std::string("{criterion: ") + criterion + ", g_threshold_mm: 5.7}");
    CHECK(r.Process(w.a0.key(), InputsOf(w.a0, 1)).Count("pairs") == 0);  // nothing to register to yet
    const auto e1 = r.Process(w.a1.key(), InputsOf(w.a1, 2));
    REQUIRE(e1.Count("pairs") == 1);
    CheckPair(*e1.Get<Correspondences>("pairs"), w.a1, w.a0);
    r.EndOfScan({w.a0.scan_id, 0, w.a0.time_days, 2, 0});
    const auto e2 = r.Process(w.b0.key(), InputsOf(w.b0, 3));
    REQUIRE(e2.Count("pairs") == 1);
    CheckPair(*e2.Get<Correspondences>("pairs"), w.b0, w.a0);
    CHECK(r.metrics().Snapshot()["pairs_registered"].value == 2);
  }
}

TEST_CASE("tile_to_tile with a visual criterion names the missing descriptors") {
  const World& w = TheWorld();
  StageRunner r("register_cells.tile_to_tile", "{criterion: visual}");
  CHECK_THROWS_WITH(r.Process(w.a0.key(), InputsOf(w.a0, 1, false)), doctest::Contains("needs one descriptor per detection"));
  StageRunner spatial("register_cells.tile_to_tile", "{criterion: spatial, between_scans: false}");
  spatial.Process(w.a0.key(), InputsOf(w.a0, 1, false));
  CHECK(spatial.Process(w.a1.key(), InputsOf(w.a1, 2, false)).Count("pairs") == 1);
}

TEST_CASE("register_cells.tile_to_tile conforms to the stage contract") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "register_cells.tile_to_tile";
  spec.params_yaml = "{criterion: spatial}";
  spec.bad_params = {{"{criterion: visul}", "criterion"},
                     {"{g_threshold_mm: -1}", "g_threshold_mm"},
                     {"{l_threshold_mm: 9}", "l_threshold_mm"},
                     {"{within_scan: false, between_scans: false}", "within_scan"},
                     {"{max_iterations: 0}", "max_iterations"}};
  spec.make_inputs = [](std::uint64_t seed) {
    const World& w = TheWorld();
    std::vector<combmap::testing::InputSet> sets;
    for (const Tile* t : {&w.a0, &w.a1}) {
      const auto d = TrueDetections(*t);
      sets.push_back({{"tile", {Packet::Make(*t)}},
                      {"detections", {Packet::Make(d)}},
                      {"descriptors", {Packet::Make(IdDescriptors(*t, d, seed))}}});
    }
    return sets;
  };
  spec.make_empty_input = [] {
    Tile t;
    Detections d;
    return combmap::testing::InputSet{{"tile", {Packet::Make(t)}}, {"detections", {Packet::Make(d)}}};
  };
  COMBMAP_CHECK_CONFORMANCE(spec);
}
