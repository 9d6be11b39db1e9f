// gantry.sim through the registry: what a pipeline gets from the simulated gantry.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include "combmap/testing/conformance.hpp"

using combmap::Tile;
using combmap::testing::StageRunner;

TEST_CASE("gantry.sim emits each scan's tiles in snake order, then its end of scan") {
  StageRunner gantry("gantry.sim", "{side: 0, max_scans: 2, season_days: 1, missing_tile_probability: 0, bee_coverage: 0.1}");
  const auto items = gantry.Drain();
  REQUIRE(items.size() == 2 * 91);
  for (int scan = 0; scan < 2; ++scan) {
    for (int t = 0; t < 90; ++t) {
      const Tile* tile = items[scan * 91 + t].Get<Tile>("tile");
      REQUIRE(tile != nullptr);
      CHECK(tile->tile_index == t);
      CHECK(tile->side == 0);
      CHECK(tile->image.cols == 1920);
      CHECK(tile->ground_truth != nullptr);
    }
    REQUIRE(items[scan * 91 + 90].boundary.has_value());
    CHECK(items[scan * 91 + 90].boundary->tiles_emitted == 90);
  }
  // Odometry differs from the truth by the scan's offset.
  const Tile* t0 = items[0].Get<Tile>("tile");
  CHECK((t0->camera_position_mm - t0->ground_truth->true_camera_position_mm).norm() < 9.0);
}

TEST_CASE("gantry.sim conforms (deterministic for a seed, bad parameters named)") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "gantry.sim";
  spec.params_yaml = "{max_scans: 1, season_days: 1, image_width_px: 320, image_height_px: 240, tile_overlap: 0.2}";
  spec.max_source_items = 6;
  spec.bad_params = {{"{bee_coverage: 0.9}", "bee_coverage"}, {"{side: 2}", "side"}, {"{scale_mm_per_px: 0}", "scale_mm_per_px"}};
  COMBMAP_CHECK_CONFORMANCE(spec);
}
