#pragma once
// Checks shared by the tests of the image-registration scan stages (register_ncc.scan,
// register_sift.scan): both are ImageScanStage with a different pair method, so the same
// behaviour is asserted for each on simulated scans with 2023 odometry.

#include <doctest/doctest.h>

#include <string>
#include <utility>
#include <vector>

#include "combmap/sim/simulator.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/tile_positions.hpp"

namespace combmap::registration::testing {

using combmap::Packet;
using combmap::Tile;

inline const combmap::sim::HiveSimulator& Simulator() {
  static const combmap::sim::HiveSimulator sim([] {
    combmap::sim::SimulatorOptions o;
    o.seed = 5;
    o.gantry.season_days = 1;
    o.gantry.num_sides = 1;
    o.gantry.missing_tile_probability = 0;
    o.odometry.odometry_profile = "2023";
    return o;
  }());
  return sim;
}

inline Tile Render(int tile_index, int scan = 0) { return Simulator().RenderTile(Simulator().PlanScans().at(scan), tile_index); }

// Mean |error| over x and y of grid neighbours' relative positions, px.
inline double NeighbourError_px(const std::vector<Tile>& tiles, const std::vector<Eigen::Vector2d>& positions) {
  double sum = 0;
  int n = 0;
  for (std::size_t a = 0; a < tiles.size(); ++a)
    for (std::size_t b = a + 1; b < tiles.size(); ++b) {
      if (std::abs(tiles[a].grid_row - tiles[b].grid_row) + std::abs(tiles[a].grid_col - tiles[b].grid_col) != 1) continue;
      const Eigen::Vector2d truth =
          tiles[b].ground_truth->true_camera_position_mm - tiles[a].ground_truth->true_camera_position_mm;
      sum += ((positions[b] - positions[a] - truth) / tiles[a].scale_mm_per_px).cwiseAbs().sum() / 2;
      ++n;
    }
  REQUIRE(n > 0);
  return sum / n;
}

struct ScanRun {
  std::vector<Tile> tiles;
  std::vector<int> pairs_per_tile;
  const combmap::TilePositions* positions = nullptr;
  combmap::testing::Emitted end;
};

inline ScanRun RunScan(combmap::testing::StageRunner& runner, int tiles) {
  ScanRun run;
  for (int j = 0; j < tiles; ++j) {
    run.tiles.push_back(Render(j));
    const auto out = runner.Process(run.tiles.back().key(), {{"tile", Packet::Make(run.tiles.back())}});
    run.pairs_per_tile.push_back(static_cast<int>(out.Count("pairs")));
    for (std::size_t i = 0; i < out.Count("pairs"); ++i) {
      const auto* c = out.Get<combmap::Correspondences>("pairs", i);
      CHECK(c->moving == run.tiles.back().key());
      CHECK(c->criterion == combmap::RegistrationCriterion::kImage);
      CHECK(c->pairs.empty());
    }
  }
  run.end = runner.EndOfScan({0, 0, 0, tiles, 0});
  run.positions = run.end.Get<combmap::TilePositions>("positions");
  return run;
}


// Each tile is registered to the grid neighbours already seen; at the end of the scan the least
// squares halves the neighbours' relative error at least.
inline void CheckRegistersNeighboursAndRefines(const std::string& stage, const std::string& method) {
  combmap::testing::StageRunner runner(stage);
  const ScanRun run = RunScan(runner, 20);  // two rows of the snake
  // Row 0: each tile has its left neighbour; row 1 runs back: the first has the tile above, every
  // later one the previous tile and the one above.
  std::vector<int> expected(20, 2);
  expected[0] = 0;
  for (int j = 1; j < 10; ++j) expected[j] = 1;
  expected[10] = 1;
  CHECK(run.pairs_per_tile == expected);

  REQUIRE(run.positions != nullptr);
  CHECK(run.positions->least_squares);
  REQUIRE(run.positions->tiles.size() == 20);
  CHECK((run.positions->tiles[0].camera_position_mm - run.tiles[0].camera_position_mm).norm() < 1e-9);
  std::vector<Eigen::Vector2d> odometry, refined;
  int registered = 0;
  for (std::size_t i = 0; i < run.tiles.size(); ++i) {
    const auto& p = run.positions->tiles[i];
    CHECK(p.key == run.tiles[i].key());
    CHECK((p.odometry_mm - run.tiles[i].camera_position_mm).norm() == 0);
    // A tile whose every pair is invalid (its error exceeds the window) keeps its odometry.
    if (!p.registered) CHECK((p.camera_position_mm - p.odometry_mm).norm() == 0);
    registered += p.registered;
    odometry.push_back(run.tiles[i].camera_position_mm);
    refined.push_back(p.camera_position_mm);
  }
  CHECK(registered >= 16);
  const double before = NeighbourError_px(run.tiles, odometry), after = NeighbourError_px(run.tiles, refined);
  MESSAGE("neighbour error, px: odometry " << before << ", " << method << " + least squares " << after);
  CHECK(before > 5);
  CHECK(after < 0.5 * before);

  const auto metrics = runner.metrics().Snapshot();
  CHECK(metrics.at("pairs").value == 28);
  CHECK(metrics.at("refined_error_x_px").value < 0.5 * metrics.at("odometry_error_x_px").value);
  CHECK(metrics.count("residual_rms_mm") == 1);
}

// Without least squares each tile takes its best pair, chained from the first tile.
inline void CheckChainsWithoutLeastSquares(const std::string& stage) {
  combmap::testing::StageRunner runner(stage, "{global_least_squares: false}");
  const ScanRun run = RunScan(runner, 12);
  REQUIRE(run.positions != nullptr);
  CHECK_FALSE(run.positions->least_squares);
  std::vector<Eigen::Vector2d> odometry, chained;
  for (std::size_t i = 0; i < run.tiles.size(); ++i) {
    odometry.push_back(run.tiles[i].camera_position_mm);
    chained.push_back(run.positions->tiles[i].camera_position_mm);
  }
  CHECK(NeighbourError_px(run.tiles, chained) < 0.5 * NeighbourError_px(run.tiles, odometry));
}

// Tiles of the next scan before the end of the current one are an error.
inline void CheckRefusesNextScanEarly(const std::string& stage) {
  combmap::testing::StageRunner runner(stage);
  const Tile a = Render(0, 0), b = Render(0, 1);
  runner.Process(a.key(), {{"tile", Packet::Make(a)}});
  CHECK_THROWS_WITH(runner.Process(b.key(), {{"tile", Packet::Make(b)}}), doctest::Contains("before the end of scan"));
}

inline void CheckConforms(const std::string& stage, std::vector<std::pair<std::string, std::string>> bad_params) {
  combmap::testing::ConformanceSpec spec;
  spec.stage = stage;
  spec.bad_params = std::move(bad_params);
  spec.make_inputs = [](std::uint64_t seed) {
    std::vector<combmap::testing::InputSet> in;
    for (int j = 0; j < 3; ++j) in.push_back({{"tile", {Packet::Make(Render(static_cast<int>(seed % 5) + j))}}});
    return in;
  };
  COMBMAP_CHECK_CONFORMANCE(spec);
}

}  // namespace combmap::registration::testing
