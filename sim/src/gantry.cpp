// Gantry: the tile grid of a side, the snake path over it, scan times and odometry errors.

#include <algorithm>
#include <cmath>

#include "internal.hpp"

namespace combmap::sim {

TileGrid SnakePath(const std::vector<double>& region, double fov_w, double fov_h, double overlap) {
  // The fewest tiles with the requested overlap that cover the region, centred on it.
  auto count = [&](double extent, double fov) {
    const double step = fov * (1 - overlap);
    if (extent <= fov) return 1;
    return static_cast<int>(std::ceil((extent - fov) / step - 1e-9)) + 1;
  };
  TileGrid grid;
  grid.cols = count(region[2] - region[0], fov_w);
  grid.rows = count(region[3] - region[1], fov_h);
  const double step_x = fov_w * (1 - overlap), step_y = fov_h * (1 - overlap);
  const double x0 = 0.5 * (region[0] + region[2]) - 0.5 * (grid.cols - 1) * step_x;
  const double y0 = 0.5 * (region[1] + region[3]) - 0.5 * (grid.rows - 1) * step_y;
  int index = 0;
  for (int r = 0; r < grid.rows; ++r) {
    for (int k = 0; k < grid.cols; ++k) {
      const int c = r % 2 == 0 ? k : grid.cols - 1 - k;  // boustrophedon: no long return moves
      PlannedTile t;
      t.tile_index = index++;
      t.grid_row = r;
      t.grid_col = c;
      t.true_position_mm = {x0 + c * step_x, y0 + r * step_y};
      t.odometry_position_mm = t.true_position_mm;
      grid.tiles.push_back(t);
    }
  }
  return grid;
}

}  // namespace combmap::sim

namespace combmap::sim::detail {

TileGrid MakeGrid(const SimulatorOptions& o, int side) {
  const auto& g = o.gantry;
  return SnakePath(side == 0 ? g.scan_region_side0_mm : g.scan_region_side1_mm,
                   o.render.image_width_px * o.render.scale_mm_per_px, o.render.image_height_px * o.render.scale_mm_per_px,
                   g.tile_overlap);
}

Eigen::Vector2d SampleScanOffset(const OdometryOptions& o, Rng& rng) {
  const double sigma = o.EffectiveSigma_mm(), max = o.EffectiveMax_mm();
  if (sigma <= 0 || max <= 0) return {0, 0};
  // Rayleigh magnitude (isotropic Gaussian error of the corner-marker homography), truncated at
  // max by inverting the truncated distribution function (no rejection loop).
  const double tail = 1 - std::exp(-max * max / (2 * sigma * sigma));
  const double r = sigma * std::sqrt(-2 * std::log(1 - rng.Uniform() * tail));
  const double a = rng.Uniform(0, 2 * kPi);
  return {r * std::cos(a), r * std::sin(a)};
}

std::vector<ScanPlan> MakePlans(const SimulatorOptions& o) {
  const auto& g = o.gantry;
  std::vector<TileGrid> grids;
  for (int side = 0; side < g.num_sides; ++side) grids.push_back(MakeGrid(o, side));
  std::vector<ScanPlan> plans;
  const int slots = static_cast<int>(std::ceil(g.season_days * g.scans_per_day - 1e-9));
  for (int slot = 0; slot < slots; ++slot) {
    Rng time_rng(StreamSeed({static_cast<std::uint64_t>(o.seed), kTagScanTimes, static_cast<std::uint64_t>(slot)}));
    const double nominal = std::floor(static_cast<double>(slot) / g.scans_per_day) +
                           (g.first_scan_hour + (slot % g.scans_per_day) * 24.0 / g.scans_per_day) / 24.0;
    double start = nominal + time_rng.Normal(0, g.scan_time_jitter_hours) / 24.0;
    start = std::clamp(start, 0.0, g.season_days);
    // The sides are scanned one after the other, a minute apart.
    for (int side = 0; side < g.num_sides; ++side) {
      Rng rng(StreamSeed({static_cast<std::uint64_t>(o.seed), kTagOdometry, static_cast<std::uint64_t>(slot),
                          static_cast<std::uint64_t>(side)}));
      ScanPlan plan;
      plan.side = side;
      plan.time_days = start;
      plan.odometry_offset_mm = SampleScanOffset(o.odometry, rng);
      plan.tiles = grids[side].tiles;
      for (auto& t : plan.tiles) {
        t.time_days = start + t.tile_index * g.seconds_per_tile / 86400.0;
        t.odometry_position_mm = t.true_position_mm + plan.odometry_offset_mm +
                                 Eigen::Vector2d(rng.Normal(0, o.odometry.EffectiveTileNoise_mm()),
                                                 rng.Normal(0, o.odometry.EffectiveTileNoise_mm()));
        t.missing = rng.Bernoulli(g.missing_tile_probability);
      }
      start = plan.tiles.back().time_days + 60.0 / 86400.0;
      plans.push_back(std::move(plan));
    }
  }
  std::stable_sort(plans.begin(), plans.end(), [](const ScanPlan& a, const ScanPlan& b) { return a.time_days < b.time_days; });
  for (std::size_t i = 0; i < plans.size(); ++i) plans[i].scan_id = static_cast<std::int64_t>(i);
  return plans;
}

}  // namespace combmap::sim::detail
