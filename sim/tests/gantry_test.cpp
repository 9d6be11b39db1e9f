#include <doctest/doctest.h>

#include <cmath>

#include "test_util.hpp"

using namespace combmap::sim;

TEST_CASE("default tile grids have 90 tiles on side 0 and 80 on side 1") {
  const HiveSimulator sim(testing::FastOptions(2));
  CHECK(sim.Grid(0).tiles.size() == 90);
  CHECK(sim.Grid(1).tiles.size() == 80);
  CHECK(sim.Grid(0).cols == 10);
  CHECK(sim.Grid(0).rows == 9);
  CHECK(sim.Grid(1).rows == 8);
  // The zoomed alternative (25 um/px, 10 % overlap) over the same regions gives the same counts.
  auto o = testing::FastOptions(2);
  o.render.scale_mm_per_px = 0.025;
  o.gantry.tile_overlap = 0.10;
  const HiveSimulator zoomed(o);
  CHECK(zoomed.Grid(0).tiles.size() == 90);
  CHECK(zoomed.Grid(1).tiles.size() == 80);
  for (const auto& plan : sim.PlanScans()) CHECK(plan.tiles.size() == (plan.side == 0 ? 90u : 80u));
}

TEST_CASE("the snake path visits neighbouring tiles one after another and covers the region") {
  const HiveSimulator sim(testing::FastOptions(2));
  const TileGrid g = sim.Grid(0);
  const double step_x = 1920 * 0.067 * (1 - 0.73), step_y = 1080 * 0.067 * (1 - 0.73);
  for (std::size_t j = 1; j < g.tiles.size(); ++j) {
    const auto d = g.tiles[j].true_position_mm - g.tiles[j - 1].true_position_mm;
    CHECK(std::abs(g.tiles[j].grid_row - g.tiles[j - 1].grid_row) + std::abs(g.tiles[j].grid_col - g.tiles[j - 1].grid_col) == 1);
    CHECK((std::abs(std::abs(d.x()) - step_x) < 1e-9 || std::abs(std::abs(d.y()) - step_y) < 1e-9));
    CHECK(g.tiles[j].tile_index == static_cast<int>(j));
  }
  double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  for (const auto& t : g.tiles) {
    x0 = std::min(x0, t.true_position_mm.x()); x1 = std::max(x1, t.true_position_mm.x());
    y0 = std::min(y0, t.true_position_mm.y()); y1 = std::max(y1, t.true_position_mm.y());
  }
  CHECK(x0 - 0.5 * 1920 * 0.067 <= 0);
  CHECK(x1 + 0.5 * 1920 * 0.067 >= 420);
  CHECK(y0 - 0.5 * 1080 * 0.067 <= 0);
  CHECK(y1 + 0.5 * 1080 * 0.067 >= 220);
}

TEST_CASE("scans come at irregular times, both sides, ids in time order, a few tiles missing") {
  auto o = testing::FastOptions(20);
  o.gantry.missing_tile_probability = 0.01;
  const HiveSimulator sim(o);
  const auto plans = sim.PlanScans();
  CHECK(plans.size() == 20u * 2 * 2);
  int missing = 0, tiles = 0;
  double max_dev_h = 0;
  for (std::size_t i = 0; i < plans.size(); ++i) {
    CHECK(plans[i].scan_id == static_cast<std::int64_t>(i));
    if (i > 0) CHECK(plans[i].time_days >= plans[i - 1].time_days);
    const double hours = std::fmod(plans[i].time_days * 24, 12.0);
    max_dev_h = std::max(max_dev_h, std::min(hours, 12 - hours));
    for (const auto& t : plans[i].tiles) { missing += t.missing; ++tiles; CHECK(t.time_days >= plans[i].time_days); }
  }
  CHECK(max_dev_h > 0.3);  // jittered, not on the hour
  CHECK(missing > 0);
  CHECK(missing < tiles / 20);
}

TEST_CASE("odometry offsets: 2023 profile under 5.7 mm for 97.5 % of scans and under 8.5 mm always; fixed under 4.1 mm") {
  auto o = testing::FastOptions(100);
  o.gantry.scans_per_day = 10;
  o.gantry.missing_tile_probability = 0;
  {
    const HiveSimulator sim(o);
    const auto plans = sim.PlanScans();
    REQUIRE(plans.size() == 2000);
    std::vector<double> offsets, tile_noise;
    for (const auto& p : plans) {
      offsets.push_back(p.odometry_offset_mm.norm());
      for (const auto& t : p.tiles) {
        const Eigen::Vector2d e = t.odometry_position_mm - t.true_position_mm - p.odometry_offset_mm;
        tile_noise.push_back(e.x());
      }
    }
    CHECK(testing::Percentile(offsets, 0.975) < 5.7);
    CHECK(testing::Percentile(offsets, 0.975) > 4.0);  // the 2023 bug is real, not tiny
    CHECK(testing::Percentile(offsets, 1.0) < 8.5);
    double ss = 0;
    for (double e : tile_noise) ss += e * e;
    CHECK(std::sqrt(ss / tile_noise.size()) == doctest::Approx(0.6).epsilon(0.05));  // the 2023 tile noise
  }
  {
    o.odometry.odometry_profile = "fixed";
    const HiveSimulator sim(o);
    std::vector<double> offsets, neighbour_error;
    for (const auto& p : sim.PlanScans()) {
      offsets.push_back(p.odometry_offset_mm.norm());
      for (std::size_t t = 1; t < p.tiles.size(); ++t) {
        const Eigen::Vector2d odo = p.tiles[t].odometry_position_mm - p.tiles[t - 1].odometry_position_mm;
        const Eigen::Vector2d truth = p.tiles[t].true_position_mm - p.tiles[t - 1].true_position_mm;
        neighbour_error.push_back(std::abs((odo - truth).x()));
      }
    }
    CHECK(testing::Percentile(offsets, 1.0) < 4.1);
    // Neighbouring tiles: the thesis's IS2 odometry error, ~0.11 mm (1.67 px at 67 um/px).
    CHECK(testing::Percentile(neighbour_error, 0.5) == doctest::Approx(0.11).epsilon(0.3));
  }
}
