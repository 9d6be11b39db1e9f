// Detector benchmark: time per 1920 x 1080 simulated tile at 67 um/px (bees 35 %), median over
// tiles. Goals on this 2-core machine: CHT <= 150 ms. YOLO and Faster R-CNN join here (with the
// same models run by PyTorch eager for the ratio) when their plugins land.

#include <fmt/format.h>

#include <algorithm>
#include <chrono>

#include "combmap/sim/simulator.hpp"
#include "hough_detector.hpp"

int main() {
  combmap::sim::SimulatorOptions o;
  o.gantry.season_days = 1;
  o.render.bee_coverage = 0.35;
  const combmap::sim::HiveSimulator sim(o);
  const auto plan = sim.PlanScans().front();
  std::vector<combmap::Tile> tiles;
  for (int t = 0; t < 12; ++t) tiles.push_back(sim.RenderTile(plan, t * 7));

  auto median_ms = [&](const combmap::detect_cht::HoughOptions& options) {
    std::vector<double> ms;
    std::size_t cells = 0;
    for (const auto& tile : tiles) {
      const auto start = std::chrono::steady_clock::now();
      cells += combmap::detect_cht::DetectCells(tile.image, tile.scale_mm_per_px, options).size();
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    }
    std::sort(ms.begin(), ms.end());
    return std::pair(ms[ms.size() / 2], cells / tiles.size());
  };
  fmt::print("detector on {} tiles of {}x{} px at {} mm/px (median per tile)\n", tiles.size(), tiles[0].image.cols,
             tiles[0].image.rows, tiles[0].scale_mm_per_px);
  for (const auto& [contrast, denoise] : std::vector<std::pair<std::string, std::string>>{
           {"clahe", "bilateral"}, {"clahe", "gaussian"}, {"equalize", "gaussian"}}) {
    combmap::detect_cht::HoughOptions options;
    options.contrast = contrast;
    options.denoise = denoise;
    const auto [ms, cells] = median_ms(options);
    fmt::print("  CHT {:8} + {:9}  {:7.1f} ms  {:4} detections/tile  (goal <= 150 ms)\n", contrast, denoise, ms, cells);
  }
}
