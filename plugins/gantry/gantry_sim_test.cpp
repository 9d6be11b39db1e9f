// gantry.sim through the registry: what a pipeline gets from the simulated gantry.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include "combmap/imaging/burst_fusion.hpp"
#include "combmap/sim/simulator.hpp"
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
  spec.bad_params = {{"{bee_coverage: 0.9}", "bee_coverage"}, {"{side: 2}", "side"}, {"{scale_mm_per_px: 0}", "scale_mm_per_px"},
                     {"{frames_per_stop: 40}", "frames_per_stop"}, {"{frames_per_stop: 9}", "seconds_per_tile"}};
  COMBMAP_CHECK_CONFORMANCE(spec);
}

namespace {
// A small burst world: 5 frames a stop over a 480 x 360 px tile at 0.134 mm/px.
const std::string kBurstParams =
    "{side: 0, max_scans: 1, season_days: 1, image_width_px: 480, image_height_px: 360, scale_mm_per_px: 0.134, "
    "tile_overlap: 0.2, missing_tile_probability: 0, bee_coverage: 0.35, frames_per_stop: 5, seconds_per_tile: 6";

// The simulator's own 5 frames of the first scan's tile 0 in that world.
std::vector<cv::Mat> FramesOfFirstTile() {
  combmap::sim::SimulatorOptions o;
  o.gantry.season_days = 1;
  o.render.image_width_px = 480;
  o.render.image_height_px = 360;
  o.render.scale_mm_per_px = 0.134;
  o.gantry.tile_overlap = 0.2;
  o.gantry.missing_tile_probability = 0;
  o.render.bee_coverage = 0.35;
  o.burst.frames_per_stop = 5;
  o.gantry.seconds_per_tile = 6;
  const combmap::sim::HiveSimulator sim(o);
  const auto plan = sim.PlanScans().front();
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 5; ++k) frames.push_back(sim.RenderFrame(plan, 0, k).image);
  return frames;
}

int Hidden(const combmap::Tile& t) {
  int n = 0;
  for (const auto& c : t.ground_truth->cells) n += c.visibility == combmap::CellVisibility::kHiddenByBee;
  return n;
}

// Cells hidden by bees over every tile a source emitted.
template <class Items>
int HiddenInEveryTile(const Items& items) {
  int n = 0;
  for (const auto& item : items)
    if (!item.boundary) n += Hidden(*item.template Get<Tile>("tile"));
  return n;
}
}  // namespace

TEST_CASE("gantry.sim with a burst per stop: the median tile is the median of the frames, its truth hides fewer cells") {
  StageRunner median("gantry.sim", kBurstParams + ", burst_fuse: median}");
  StageRunner first("gantry.sim", kBurstParams + "}");
  const auto fused_items = median.Drain(), first_items = first.Drain();
  REQUIRE(fused_items.size() == first_items.size());
  const std::vector<cv::Mat> frames = FramesOfFirstTile();
  const Tile* t0 = fused_items[0].Get<Tile>("tile");
  REQUIRE(t0 != nullptr);
  CHECK(cv::norm(t0->image, combmap::imaging::MedianOfFrames(frames), cv::NORM_INF) == 0);
  CHECK(cv::norm(first_items[0].Get<Tile>("tile")->image, frames[0], cv::NORM_INF) == 0);
  const int hidden_fused = HiddenInEveryTile(fused_items), hidden_first = HiddenInEveryTile(first_items);
  MESSAGE("cells hidden by bees, first frame ", hidden_first, ", median of 5 ", hidden_fused);
  CHECK(hidden_first > 0);
  CHECK(hidden_fused < hidden_first);
  CHECK_THROWS_WITH(StageRunner("gantry.sim", "{burst_fuse: median}"), doctest::Contains("needs frames_per_stop > 1"));
}

TEST_CASE("gantry.sim with a burst per stop: the consensus tile is the frames' consensus, its truth hides fewer cells than the median's") {
  StageRunner consensus("gantry.sim", kBurstParams + ", burst_fuse: consensus}");
  StageRunner median("gantry.sim", kBurstParams + ", burst_fuse: median}");
  const auto agreed_items = consensus.Drain(), median_items = median.Drain();
  REQUIRE(agreed_items.size() == median_items.size());
  const std::vector<cv::Mat> frames = FramesOfFirstTile();
  const Tile* t0 = agreed_items[0].Get<Tile>("tile");
  REQUIRE(t0 != nullptr);
  CHECK(cv::norm(t0->image, combmap::imaging::ConsensusOfFrames(frames), cv::NORM_INF) == 0);
  const int hidden_agreed = HiddenInEveryTile(agreed_items), hidden_median = HiddenInEveryTile(median_items);
  MESSAGE("cells hidden by bees, median of 5 ", hidden_median, ", consensus of 5 ", hidden_agreed);
  CHECK(hidden_median > 0);
  CHECK(hidden_agreed < hidden_median);
}
