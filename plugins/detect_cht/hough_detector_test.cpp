// detect_cht.hough on simulated tiles with ground truth.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include "combmap/cell_truth.hpp"
#include "combmap/sim/simulator.hpp"
#include "combmap/testing/conformance.hpp"
#include "hough_detector.hpp"

using combmap::Tile;

namespace {
// Shares of the detections on a cell of the lattice / on an open cell, measured 2026-12-17 on
// world 1 (the simulator's default seed; CHT learns nothing), tile 40: 77.2 % / 21.3 % at
// 67 um/px and 60.0 % / 1.8 % at 25 um/px without bees, 65.4 % / 14.4 % at 67 um/px with bees
// 30 %. CHT finds circles, capped cells included (tile 40 at 25 um/px is mostly capped brood and
// honey). The bounds are the figures less about a tenth of the lattice figure and a sixth of the
// open one, so a detector that starts finding circles on bees or wax fails.
constexpr double kLatticePrecision67BeeFree = 0.70, kLatticePrecision25BeeFree = 0.54, kLatticePrecisionWithBees = 0.59;
constexpr double kOpenPrecision67BeeFree = 0.18, kOpenPrecision25BeeFree = 0.015, kOpenPrecisionWithBees = 0.12;

Tile SimulatedTile(double scale_mm_per_px, double bees, int tile_index = 40) {
  combmap::sim::SimulatorOptions o;
  o.render.scale_mm_per_px = scale_mm_per_px;
  o.render.bee_coverage = bees;
  o.gantry.season_days = 1;
  o.gantry.tile_overlap = scale_mm_per_px < 0.04 ? 0.1 : 0.73;
  combmap::sim::HiveSimulator sim(o);
  const auto plans = sim.PlanScans();
  return sim.RenderTile(plans.front(), tile_index);
}

// Share of the fully visible open cells that some detection centre lies within half a radius of.
double Recall(const Tile& tile, const std::vector<combmap::Detection>& dets) {
  int open = 0, found = 0;
  for (const auto& c : tile.ground_truth->cells) {
    if (c.visibility != combmap::CellVisibility::kFullyVisible || combmap::IsCapped(c)) continue;
    ++open;
    for (const auto& d : dets) {
      if ((d.centre_px - c.centre_px).norm() < 0.5 * c.radius_px) {
        ++found;
        break;
      }
    }
  }
  REQUIRE(open > 0);
  return static_cast<double>(found) / open;
}

// Share of the detections whose centre lies within half a radius of a true cell: of any cell of
// the lattice (a circle on a bee or on bare wax counts against it), or, with open_only, of an
// open cell (fully visible or cut by the border or a bee; a capped cell counts against it too).
double Precision(const Tile& tile, const std::vector<combmap::Detection>& dets, bool open_only) {
  REQUIRE(!dets.empty());
  int right = 0;
  for (const auto& d : dets) {
    for (const auto& c : tile.ground_truth->cells) {
      const bool open = c.visibility == combmap::CellVisibility::kFullyVisible ||
                        c.visibility == combmap::CellVisibility::kPartiallyOccluded;
      if ((open || !open_only) && (d.centre_px - c.centre_px).norm() < 0.5 * c.radius_px) {
        ++right;
        break;
      }
    }
  }
  return static_cast<double>(right) / dets.size();
}
}  // namespace

TEST_CASE("detect_cht finds the open cells of a bee-free tile at 67 and at 25 um/px with one parameter set") {
  const combmap::detect_cht::HoughOptions options;
  for (double scale : {0.067, 0.025}) {
    CAPTURE(scale);
    const Tile tile = SimulatedTile(scale, 0.0);
    const auto dets = combmap::detect_cht::DetectCells(tile.image, tile.scale_mm_per_px, options);
    CHECK(Recall(tile, dets) >= 0.9);
    const double lattice = Precision(tile, dets, false), open = Precision(tile, dets, true);
    MESSAGE("precision on the lattice " << lattice << ", on open cells " << open);
    CHECK(lattice >= (scale > 0.05 ? kLatticePrecision67BeeFree : kLatticePrecision25BeeFree));
    CHECK(open >= (scale > 0.05 ? kOpenPrecision67BeeFree : kOpenPrecision25BeeFree));
    for (const auto& d : dets) {
      CHECK(d.detection_class == combmap::DetectionClass::kFullyVisible);
      CHECK(d.radius_px * scale >= options.min_radius_mm * 0.95);
      CHECK(d.radius_px * scale <= options.max_radius_mm * 1.05);
    }
  }
}

TEST_CASE("detect_cht on a tile with bees keeps its share of detections on open cells") {
  const Tile tile = SimulatedTile(0.067, 0.3);
  const auto dets = combmap::detect_cht::DetectCells(tile.image, tile.scale_mm_per_px, {});
  const double lattice = Precision(tile, dets, false), open = Precision(tile, dets, true);
  MESSAGE("precision on the lattice " << lattice << ", on open cells " << open);
  CHECK(lattice >= kLatticePrecisionWithBees);
  CHECK(open >= kOpenPrecisionWithBees);
}

TEST_CASE("detect_cht detections survive class-agnostic NMS at IoU 0.3") {
  const Tile tile = SimulatedTile(0.067, 0.3);
  const auto dets = combmap::detect_cht::DetectCells(tile.image, tile.scale_mm_per_px, {});
  // With nothing detected every pair would trivially pass: the tile holds hundreds of cells.
  REQUIRE(dets.size() >= 100);
  for (std::size_t i = 0; i < dets.size(); ++i)
    for (std::size_t j = i + 1; j < dets.size(); ++j) CHECK(combmap::IoU(dets[i].box_px, dets[j].box_px) <= 0.3 + 1e-9);
}

TEST_CASE("detect_cht.hough conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "detect_cht.hough";
  spec.bad_params = {{"{min_radius_mm: 3, max_radius_mm: 2}", "max_radius_mm"},
                     {"{contrast: sharpen}", "contrast"},
                     {"{min_distance_mm: 0}", "min_distance_mm"}};
  spec.make_inputs = [](std::uint64_t seed) {
    std::vector<combmap::testing::InputSet> in;
    in.push_back({{"tile", {combmap::Packet::Make(SimulatedTile(0.067, 0.2, static_cast<int>(seed % 90)))}}});
    return in;
  };
  spec.make_empty_input = [] { return combmap::testing::InputSet{{"tile", {combmap::Packet::Make(Tile{})}}}; };
  COMBMAP_CHECK_CONFORMANCE(spec);
}
