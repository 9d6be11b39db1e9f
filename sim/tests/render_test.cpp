#include <doctest/doctest.h>

#include <opencv2/core.hpp>
#include <thread>

#include "combmap/cell_truth.hpp"
#include "test_util.hpp"

using namespace combmap::sim;
using combmap::CellVisibility;
using combmap::Tile;
using combmap::TrueCellContent;

namespace {

bool SameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

bool SameTruth(const combmap::TileGroundTruth& a, const combmap::TileGroundTruth& b) {
  if (a.true_camera_position_mm != b.true_camera_position_mm || a.cells.size() != b.cells.size()) return false;
  for (std::size_t i = 0; i < a.cells.size(); ++i) {
    const auto &x = a.cells[i], &y = b.cells[i];
    if (x.cell_id != y.cell_id || x.centre_px != y.centre_px || x.content != y.content || x.day_in_stage != y.day_in_stage ||
        x.visibility != y.visibility || x.drone_cell != y.drone_cell)
      return false;
  }
  return true;
}

}  // namespace

TEST_CASE("identical seed gives identical image bytes and ground truth, in any thread; another seed differs") {
  const auto o = testing::FastOptions(3);
  const HiveSimulator a(o), b(o);
  const auto plans = a.PlanScans();
  const Tile ta = a.RenderTile(plans[1], 40);
  Tile tb;
  std::thread worker([&] { tb = b.RenderTile(b.PlanScans()[1], 40); });  // other thread, other instance
  const Tile tc = a.RenderTile(plans[1], 41);                              // interleaved render
  worker.join();
  CHECK(SameImage(ta.image, tb.image));
  CHECK(SameTruth(*ta.ground_truth, *tb.ground_truth));
  CHECK_FALSE(SameImage(ta.image, tc.image));

  auto o2 = o;
  o2.seed = 2;
  const HiveSimulator other(o2);
  const Tile td = other.RenderTile(other.PlanScans()[1], 40);
  CHECK_FALSE(SameImage(ta.image, td.image));
  CHECK_FALSE(SameTruth(*ta.ground_truth, *td.ground_truth));
}

TEST_CASE("tile fields are filled and ground truth pixels match Tile::PixelToHive_mm") {
  const HiveSimulator sim(testing::FastOptions(3));
  const auto plans = sim.PlanScans();
  const ScanPlan& plan = plans[2];
  const Tile tile = sim.RenderTile(plan, 44);
  CHECK(tile.scan_id == plan.scan_id);
  CHECK(tile.side == plan.side);
  CHECK(tile.tile_index == 44);
  CHECK(tile.grid_row == plan.tiles[44].grid_row);
  CHECK(tile.grid_col == plan.tiles[44].grid_col);
  CHECK(tile.time_days == plan.tiles[44].time_days);
  CHECK(tile.camera_position_mm == plan.tiles[44].odometry_position_mm);
  CHECK(tile.scale_mm_per_px == 0.067);
  CHECK(tile.image.type() == CV_8UC1);
  CHECK(tile.image.cols == 1920);
  CHECK(tile.image.rows == 1080);
  REQUIRE(tile.ground_truth);
  const auto& gt = *tile.ground_truth;
  CHECK(gt.true_camera_position_mm == plan.tiles[44].true_position_mm);
  REQUIRE(gt.cells.size() > 150);

  Tile truth_frame = tile;  // the same tile placed at its true position
  truth_frame.camera_position_mm = gt.true_camera_position_mm;
  int visibility[3] = {0, 0, 0};
  int capped_in_view[3] = {0, 0, 0};
  for (const auto& c : gt.cells) {
    CHECK((truth_frame.PixelToHive_mm(c.centre_px) - c.centre_mm).norm() < 1e-9);
    CHECK((truth_frame.HiveToPixel_px(c.centre_mm) - c.centre_px).norm() < 1e-9);
    CHECK(c.radius_px * tile.scale_mm_per_px == doctest::Approx(c.radius_mm));
    CHECK(c.centre_px.x() >= 0);
    CHECK(c.centre_px.x() < 1920);
    CHECK(c.centre_px.y() >= 0);
    CHECK(c.centre_px.y() < 1080);
    const auto st = sim.StateAt(tile.side, c.cell_id, tile.time_days);
    CHECK(st.content == c.content);
    CHECK(st.day_in_stage == c.day_in_stage);
    const bool capped = c.content == TrueCellContent::kHoney || c.content == TrueCellContent::kWorkerCapped ||
                        c.content == TrueCellContent::kDroneCapped;
    CHECK(combmap::IsCapped(c) == capped);
    visibility[static_cast<int>(c.visibility)]++;
    if (capped) capped_in_view[static_cast<int>(c.visibility)]++;
  }
  // Through the odometry the same cells are off by exactly the odometry error.
  const Eigen::Vector2d err = tile.camera_position_mm - gt.true_camera_position_mm;
  CHECK((tile.PixelToHive_mm(gt.cells[0].centre_px) - gt.cells[0].centre_mm - err).norm() < 1e-9);
  for (int v : visibility) CHECK(v > 0);
  // A capped cell is a cell: its capping is fully visible, cut by a bee or the border, or hidden.
  CHECK(capped_in_view[0] > 0);
  CHECK(capped_in_view[1] > 0);
  // Every cell whose centre is in the image is listed.
  const auto& comb = sim.comb(tile.side);
  int expected = 0;
  for (const auto& c : comb.cells) {
    const auto px = truth_frame.HiveToPixel_px(c.centre_mm);
    expected += px.x() >= 0 && px.y() >= 0 && px.x() < 1920 && px.y() < 1080;
  }
  CHECK(expected == static_cast<int>(gt.cells.size()));
}

TEST_CASE("bee coverage of a tile follows bee_coverage" * doctest::test_suite("slow")) {
  for (double coverage : {0.0, 0.15, 0.4, 0.7}) {
    auto o = testing::FastOptions(2);
    o.render.bee_coverage = coverage;
    o.render.bee_nest_preference = 0;
    const HiveSimulator sim(o);
    const auto plans = sim.PlanScans();
    double sum = 0;
    int n = 0;
    for (int scan : {0, 2}) {
      for (int j : {23, 35, 44, 56}) {  // interior tiles of side 0
        TileExtras extras;
        const Tile t = sim.RenderTile(plans[scan], j, &extras);
        REQUIRE(extras.bee_mask.size() == t.image.size());
        sum += cv::countNonZero(extras.bee_mask) / static_cast<double>(extras.bee_mask.total());
        ++n;
      }
    }
    const double measured = sum / n;
    CAPTURE(coverage);
    CAPTURE(measured);
    CHECK(std::abs(measured - coverage) < 0.08);
  }
}

TEST_CASE("bees move between scans") {
  const HiveSimulator sim(testing::FastOptions(2));
  const auto plans = sim.PlanScans();
  TileExtras a, b;
  sim.RenderTile(plans[0], 44, &a);
  sim.RenderTile(plans[2], 44, &b);  // same side, next scan
  REQUIRE(plans[0].side == plans[2].side);
  const double overlap = cv::countNonZero(a.bee_mask & b.bee_mask) / static_cast<double>(std::max(1, cv::countNonZero(a.bee_mask)));
  CHECK(overlap < 0.7);
}

TEST_CASE("tiles render at 25 um/px, 67 um/px and in between, with and without lens distortion" * doctest::test_suite("slow")) {
  for (double scale : {0.025, 0.041, 0.067}) {
    auto o = testing::FastOptions(2);
    o.render.scale_mm_per_px = scale;
    const HiveSimulator sim(o);
    const auto plans = sim.PlanScans();
    const Tile t = sim.RenderTile(plans[0], static_cast<int>(plans[0].tiles.size()) / 2);
    CHECK(t.image.type() == CV_8UC1);
    CHECK(t.image.size() == cv::Size(1920, 1080));
    CHECK(t.scale_mm_per_px == scale);
    cv::Scalar mean, sd;
    cv::meanStdDev(t.image, mean, sd);
    CHECK(mean[0] > 60);
    CHECK(mean[0] < 200);
    CHECK(sd[0] > 15);  // structure, not a flat image
    for (const auto& c : t.ground_truth->cells) CHECK(c.radius_px == doctest::Approx(c.radius_mm / scale));
  }
  auto o = testing::FastOptions(2);
  o.render.lens_distortion = true;
  const HiveSimulator sim(o);
  const auto plans = sim.PlanScans();
  const Tile t = sim.RenderTile(plans[0], 44);
  Tile truth_frame = t;
  truth_frame.camera_position_mm = t.ground_truth->true_camera_position_mm;
  double max_shift = 0;
  for (const auto& c : t.ground_truth->cells)
    max_shift = std::max(max_shift, (truth_frame.HiveToPixel_px(c.centre_mm) - c.centre_px).norm());
  CHECK(max_shift > 5);  // barrel distortion moves the corners' cells
}
