// classify.truth on a simulated tile: its one-hot classes are the ground truth's, and nothing
// where no true cell is or a bee hides it.
#include <doctest/doctest.h>

#include "combmap/classified.hpp"
#include "combmap/sim/simulator.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/stage_runner.hpp"
#include "combmap/testing/true_detections.hpp"
#include "truth_stage.hpp"

namespace {
combmap::Tile SimulatedTile(int tile_index) {
  combmap::sim::SimulatorOptions o;
  o.gantry.season_days = 1;
  o.render.bee_coverage = 0.35;
  combmap::sim::HiveSimulator sim(o);
  return sim.RenderTile(sim.PlanScans().front(), tile_index);
}

combmap::Detections EveryCell(const combmap::Tile& tile) {
  return combmap::testing::TrueDetections(tile, {.open_cells_only = false, .inside_image = true});
}

int OneHotClass(const combmap::ClassProbabilities& p) {
  int hot = -1, ones = 0;
  for (int k = 0; k < combmap::kNumObservationClasses; ++k)
    if (p[k] == 1.0f) hot = k, ++ones;
  return ones == 1 ? hot : -1;
}
}  // namespace

TEST_CASE("classify.truth gives each detected cell its true class, and a false detection or a hidden cell nothing") {
  const combmap::Tile tile = SimulatedTile(43);
  combmap::Detections d = EveryCell(tile);
  const std::size_t true_cells = d.cells.size();
  combmap::Detection off_lattice = d.cells.front();
  off_lattice.centre_px += Eigen::Vector2d(0.6 * off_lattice.radius_px + 2, 0);  // beyond half a radius: no cell
  d.cells.push_back(off_lattice);

  combmap::testing::StageRunner runner("classify.truth");
  const auto out = runner.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}, {"detections", combmap::Packet::Make(d)}});
  const auto& p = out.Get<combmap::CellClasses>("classes")->probabilities;
  REQUIRE(p.size() == d.cells.size());
  std::size_t hidden = 0, classified = 0;
  std::size_t i = 0;
  for (const auto& cell : tile.ground_truth->cells) {
    const bool inside = cell.centre_px.x() >= 0 && cell.centre_px.y() >= 0 && cell.centre_px.x() < tile.image.cols &&
                        cell.centre_px.y() < tile.image.rows;
    if (!inside) continue;
    REQUIRE(i < true_cells);
    if (cell.visibility == combmap::CellVisibility::kHiddenByBee) {
      ++hidden;
      CHECK_FALSE(combmap::IsClassified(p[i]));
    } else {
      ++classified;
      CHECK(OneHotClass(p[i]) == static_cast<int>(cell.observation()));
    }
    ++i;
  }
  CHECK_FALSE(combmap::IsClassified(p.back()));  // the false detection
  MESSAGE(classified << " cells classified, " << hidden << " under bees left unclassified");
  CHECK(hidden > 5);
  CHECK(classified > 100);
}

TEST_CASE("classify.truth maps detections found at another scale into the tile's pixels") {
  const combmap::Tile tile = SimulatedTile(40);
  combmap::Detections d = EveryCell(tile);
  combmap::Detections halved = d;
  halved.scale_mm_per_px = 2 * tile.scale_mm_per_px;  // detections of the tile shrunk to half size
  for (auto& c : halved.cells) c.centre_px *= 0.5, c.radius_px *= 0.5;
  const auto full = combmap::classify::TrueClasses(*tile.ground_truth, d, 1.0, 0.5);
  const auto half = combmap::classify::TrueClasses(*tile.ground_truth, halved, 2.0, 0.5);
  REQUIRE(full.size() == half.size());
  for (std::size_t i = 0; i < full.size(); ++i) CHECK(full[i] == half[i]);
  // Read without the scale factor, the halved detections land on other cells or between them.
  const auto unscaled = combmap::classify::TrueClasses(*tile.ground_truth, halved, 1.0, 0.5);
  std::size_t same = 0;
  for (std::size_t i = 0; i < full.size(); ++i) same += OneHotClass(full[i]) >= 0 && full[i] == unscaled[i];
  CHECK(same < full.size() / 2);
}

TEST_CASE("classify.truth refuses a tile without ground truth, naming the tile") {
  combmap::Tile tile = SimulatedTile(40);
  const combmap::Detections d = EveryCell(tile);
  tile.ground_truth.reset();
  combmap::testing::StageRunner runner("classify.truth");
  CHECK_THROWS_WITH(runner.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}, {"detections", combmap::Packet::Make(d)}}),
                    doctest::Contains("tile 40 of scan 0 has no ground truth"));
}

TEST_CASE("classify.truth conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "classify.truth";
  spec.bad_params = {{"{match_radius_share: 0}", "match_radius_share"}, {"{match_radius_share: 3}", "match_radius_share"}};
  spec.make_inputs = [](std::uint64_t seed) {
    const combmap::Tile tile = SimulatedTile(static_cast<int>(seed % 90));
    std::vector<combmap::testing::InputSet> in;
    in.push_back({{"tile", {combmap::Packet::Make(tile)}}, {"detections", {combmap::Packet::Make(EveryCell(tile))}}});
    return in;
  };
  COMBMAP_CHECK_CONFORMANCE(spec);
}
