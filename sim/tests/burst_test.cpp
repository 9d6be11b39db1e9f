// Bursts at a stop: frames of one stop differ only where bees are; bees walk, some stay.
#include <doctest/doctest.h>

#include <opencv2/imgproc.hpp>

#include <stdexcept>

#include "test_util.hpp"

using namespace combmap::sim;
using combmap::Tile;
using combmap::TileGroundTruth;

namespace {

// A 107 x 80 mm tile (800 x 600 px at 0.134 mm/px) over the middle of side 0, few bees.
SimulatorOptions BurstOptionsForTest(int frames) {
  SimulatorOptions o = testing::FastOptions(1);
  o.render.image_width_px = 800;
  o.render.image_height_px = 600;
  o.render.scale_mm_per_px = 0.134;
  o.render.bee_coverage = 0.05;
  o.gantry.missing_tile_probability = 0;
  o.burst.frames_per_stop = frames;
  o.gantry.seconds_per_tile = frames * o.burst.seconds_per_frame;
  return o;
}

}  // namespace

TEST_CASE("a simulated burst: comb pixels are identical across frames away from bees, bees walk and some stay") {
  const SimulatorOptions o = BurstOptionsForTest(3);
  const HiveSimulator sim(o);
  const ScanPlan plan = sim.PlanScans().front();
  const int tile = static_cast<int>(plan.tiles.size()) / 2;
  const RenderedBurst burst = sim.RenderBurst(plan, tile);
  REQUIRE(burst.frames.size() == 3);
  const std::vector<Tile>& frames = burst.frames;
  const std::vector<cv::Mat>& masks = burst.bee_masks;
  // Legs, antennae and spread wings reach up to ~6 mm beyond the body mask; bee softening,
  // defocus and 8 x 8 JPEG blocks another 16 px.
  cv::Mat near_bees = masks[0] | masks[1] | masks[2];
  const int reach_px = static_cast<int>(6 / o.render.scale_mm_per_px) + 16;
  cv::dilate(near_bees, near_bees, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * reach_px + 1, 2 * reach_px + 1}));
  const cv::Mat away = near_bees == 0;
  REQUIRE(cv::countNonZero(away) > 0.2 * away.total());  // enough comb to compare
  for (int k = 1; k < 3; ++k) {
    cv::Mat diff;
    cv::absdiff(frames[0].image, frames[k].image, diff);
    CHECK(cv::countNonZero(diff & away) == 0);
    CHECK(cv::countNonZero(diff) > 0);  // the frames do differ where bees are
    CHECK(frames[k].time_days == doctest::Approx(frames[0].time_days + k * o.burst.seconds_per_frame / 86400).epsilon(1e-12));
    CHECK(frames[k].camera_position_mm == frames[0].camera_position_mm);
  }
  // Walkers leave pixels, resting bees keep theirs.
  CHECK(cv::countNonZero(masks[0] & ~masks[2]) > 0);
  CHECK(cv::countNonZero(masks[0] & masks[1] & masks[2]) > 0);
}

TEST_CASE("frame 0 of a burst is the tile RenderTile gives, and the frame is range-checked") {
  const SimulatorOptions o = BurstOptionsForTest(2);
  const HiveSimulator sim(o);
  const ScanPlan plan = sim.PlanScans().front();
  const Tile a = sim.RenderTile(plan, 3), b = sim.RenderFrame(plan, 3, 0);
  CHECK(cv::norm(a.image, b.image, cv::NORM_INF) == 0);
  CHECK_THROWS_AS(sim.RenderFrame(plan, 3, 2), std::out_of_range);
}

TEST_CASE("TruthUnderBeeMask of a frame's own bee mask is that frame's ground truth") {
  const SimulatorOptions o = BurstOptionsForTest(2);
  const HiveSimulator sim(o);
  const ScanPlan plan = sim.PlanScans().front();
  const int tile = static_cast<int>(plan.tiles.size()) / 2;
  TileExtras extras;
  const Tile t = sim.RenderFrame(plan, tile, 1, &extras);
  const TileGroundTruth truth = sim.TruthUnderBeeMask(plan, tile, extras.bee_mask);
  REQUIRE(truth.cells.size() == t.ground_truth->cells.size());
  int hidden = 0;
  for (std::size_t i = 0; i < truth.cells.size(); ++i) {
    CHECK(truth.cells[i].cell_id == t.ground_truth->cells[i].cell_id);
    CHECK(truth.cells[i].visibility == t.ground_truth->cells[i].visibility);
    hidden += truth.cells[i].visibility == combmap::CellVisibility::kHiddenByBee;
  }
  CHECK(hidden > 0);
  // No bees: every cell inside the tile is fully visible.
  const TileGroundTruth clear = sim.TruthUnderBeeMask(plan, tile, cv::Mat::zeros(extras.bee_mask.size(), CV_8UC1));
  for (const auto& c : clear.cells) CHECK(c.visibility != combmap::CellVisibility::kHiddenByBee);
  CHECK_THROWS_AS(sim.TruthUnderBeeMask(plan, tile, cv::Mat::zeros(10, 10, CV_8UC1)), std::invalid_argument);
}

TEST_CASE("a burst that outlasts seconds_per_tile is refused, naming both fields") {
  SimulatorOptions o = testing::FastOptions(1);
  o.burst.frames_per_stop = 5;  // 4 x 1.07 s = 4.28 s > 3 s
  CHECK_THROWS_WITH_AS(HiveSimulator{o}, doctest::Contains("frames_per_stop = 5"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(HiveSimulator{o}, doctest::Contains("seconds_per_tile = 3"), std::invalid_argument);
}
