// Every detector honours the tile's scale (issue 15): the same simulated comb rendered at 25, 40,
// 67 and 90 um/px gives the same cells, at the same places in the hive frame: within 0.3 mm for
// YOLO and Faster R-CNN. The circular Hough transform resamples to its working scale too, but its
// circles move with the pixel noise of each render (measured: 20-23 % of its cells agree within
// 0.3 mm, ~70 % within 1 mm, at any of the three other scales), so for it the test asserts the
// scale-dependent part only: as many cells at every scale, and most of them within 1 mm. Each
// detector loads from its plugin through the registry, as in a pipeline, with its default YAML.
#include <doctest/doctest.h>

#include <fmt/format.h>

#include <string>
#include <vector>

#include "combmap/sim/simulator.hpp"
#include "combmap/testing/stage_runner.hpp"

namespace {

constexpr double kFieldWidthMm = 64, kFieldHeightMm = 36;
constexpr double kSameCellMm = 0.3;

// One tile showing the same 64 x 36 mm of comb (seed 11, beside the brood nest, few bees) at
// `scale_mm_per_px`.
combmap::Tile TileAt(double scale_mm_per_px) {
  combmap::sim::SimulatorOptions o;
  o.seed = 11;
  o.gantry.season_days = 1;
  o.gantry.num_sides = 1;
  o.render.scale_mm_per_px = scale_mm_per_px;
  o.render.image_width_px = static_cast<int>(std::lround(kFieldWidthMm / scale_mm_per_px));
  o.render.image_height_px = static_cast<int>(std::lround(kFieldHeightMm / scale_mm_per_px));
  o.render.bee_coverage = 0.1;
  // The region is the field of view itself (one tile), whatever the rounding of its pixels.
  const double w = o.render.image_width_px * scale_mm_per_px, h = o.render.image_height_px * scale_mm_per_px;
  o.gantry.scan_region_side0_mm = {152 - w / 2, 78 - h / 2, 152 + w / 2, 78 + h / 2};
  combmap::sim::HiveSimulator sim(o);
  const auto plan = sim.PlanScans().front();
  REQUIRE(plan.tiles.size() == 1);
  return sim.RenderTile(plan, 0);
}

// Confident detections (score >= 0.5) whose whole cell lies 3 mm inside the field, in hive mm.
std::vector<Eigen::Vector2d> CellsMm(const std::string& stage, const combmap::Tile& tile) {
  combmap::testing::StageRunner detector(stage);
  const auto out = detector.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}});
  const auto* d = out.Get<combmap::Detections>("detections");
  REQUIRE(d != nullptr);
  std::vector<Eigen::Vector2d> cells;
  const double margin_px = 3 / tile.scale_mm_per_px;
  for (const auto& c : d->cells) {
    if (c.score < 0.5f) continue;
    const auto& p = c.centre_px;
    if (p.x() < margin_px || p.y() < margin_px || p.x() > tile.image.cols - margin_px || p.y() > tile.image.rows - margin_px)
      continue;
    cells.push_back(tile.PixelToHive_mm(p));
  }
  return cells;
}

// Share of `a` with a cell of `b` within `within_mm`.
double ShareFound(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b, double within_mm) {
  if (a.empty()) return 0;
  int found = 0;
  for (const auto& p : a)
    for (const auto& q : b)
      if ((p - q).norm() < within_mm) {
        ++found;
        break;
      }
  return static_cast<double>(found) / a.size();
}

}  // namespace

TEST_CASE("every detector finds the same cells of one comb at 25, 40, 67 and 90 um/px (learned ones within 0.3 mm)") {
  const std::vector<double> scales = {0.025, 0.040, 0.067, 0.090};
  std::vector<combmap::Tile> tiles;
  for (double s : scales) tiles.push_back(TileAt(s));
  for (const std::string stage : {"detect_yolo.onnx", "detect_frcnn.onnx", "detect_cht.hough"}) {
    const auto reference = CellsMm(stage, tiles[2]);  // 67 um/px: the scale every model was made at
    INFO(stage, ": ", reference.size(), " cells at 67 um/px");
    CHECK(reference.size() > 25);
    for (std::size_t k = 0; k < scales.size(); ++k) {
      if (k == 2) continue;
      const auto cells = CellsMm(stage, tiles[k]);
      const bool hough = stage == "detect_cht.hough";
      const double within = hough ? 1.0 : kSameCellMm;
      const double kept = ShareFound(reference, cells, within), none_new = ShareFound(cells, reference, within);
      MESSAGE(fmt::format("{} at {:.0f} um/px: {} cells, {:.1f} % of the 67 um/px cells within {} mm, {:.1f} % of its own in them",
                          stage, 1000 * scales[k], cells.size(), 100 * kept, within, 100 * none_new));
      CHECK(kept >= (hough ? 0.6 : 0.9));
      CHECK(none_new >= (hough ? 0.6 : 0.9));
      CHECK(std::abs(static_cast<double>(cells.size()) - reference.size()) <= 0.15 * reference.size());
    }
  }
}
