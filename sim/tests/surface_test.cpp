// A real comb face as the simulator's comb (comb.surface_image): on a small photo with marks that
// the test draws itself, the truth is the marks, each tile is the photo cut where the gantry stood,
// bees are drawn over it, and bad files are refused naming them.

#include <doctest/doctest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "test_util.hpp"

using namespace combmap::sim;
using combmap::CellVisibility;
using combmap::Tile;
using combmap::TrueCellContent;
namespace fs = std::filesystem;

namespace {

constexpr double kPhotoMmPerPx = 0.125;     // 5.3 mm cells are 42.4 px apart
constexpr int kPhotoW = 320, kPhotoH = 240;  // 40 x 30 mm

struct Mark {
  Eigen::Vector2d px;
  bool capped;
};

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("combmap_surface_test_" + std::to_string(::getpid()));
  TempDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

// A comb photo: a hexagonal lattice of dark (open) and light (capped, every third) cells on walls
// with a position-dependent texture, so that no two crops look alike; marks as biorobotics JSON
// (label "unlabeled": open vs capped must come from the interior grey, as on the real images).
std::vector<Mark> WritePhoto(const fs::path& png) {
  cv::Mat photo(kPhotoH, kPhotoW, CV_8U);
  for (int y = 0; y < kPhotoH; ++y)
    for (int x = 0; x < kPhotoW; ++x) photo.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(130 + (x * 7 + y * 13) % 41);
  const double spacing_px = 5.3 / kPhotoMmPerPx;
  std::vector<Mark> marks;
  nlohmann::json json = nlohmann::json::array();
  int n = 0;
  for (int row = 0; row < 8; ++row)
    for (int col = 0; col < 9; ++col) {
      const Eigen::Vector2d p(20 + col * spacing_px + (row % 2) * 0.5 * spacing_px, 20 + row * spacing_px * std::sqrt(3.0) / 2);
      if (p.x() >= kPhotoW - 5 || p.y() >= kPhotoH - 5) continue;
      const bool capped = n++ % 3 == 0;
      cv::circle(photo, cv::Point(cvRound(p.x()), cvRound(p.y())), 18, cv::Scalar(capped ? 210 : 40), cv::FILLED);
      marks.push_back({p, capped});
      json.push_back({{"center_x", p.x()}, {"center_y", p.y()}, {"radius", 18}, {"label", "unlabeled"}});
    }
  REQUIRE(cv::imwrite(png.string(), photo));
  std::ofstream(fs::path(png).replace_extension(".json")) << json.dump();
  return marks;
}

// The photo and its marks, written to a folder of their own that goes away with them.
struct WrittenPhoto {
  TempDir dir;
  fs::path png = dir.path / "comb.png";
  std::vector<Mark> marks = WritePhoto(png);
  cv::Mat image = cv::imread(png.string(), cv::IMREAD_GRAYSCALE);
};

// 4 x 4 tiles of 16 x 12 mm, half overlapping, over the 40 x 30 mm photo; a clean camera, so a tile
// is exactly the photo's pixels where it stood.
SimulatorOptions PhotoOptions(const fs::path& png) {
  SimulatorOptions o;
  o.seed = 5;
  o.comb.surface_image = png.string();
  o.comb.surface_mm_per_px = kPhotoMmPerPx;
  o.gantry.num_sides = 1;
  o.gantry.season_days = 1;
  o.gantry.scans_per_day = 2;
  o.gantry.missing_tile_probability = 0;
  o.gantry.tile_overlap = 0.5;
  o.gantry.scan_region_side0_mm = {0, 0, 40, 30};
  o.odometry.odometry_profile = "fixed";
  auto& r = o.render;
  r.image_width_px = 128;
  r.image_height_px = 96;
  r.scale_mm_per_px = kPhotoMmPerPx;
  r.bee_coverage = 0;
  r.exposure_jitter = r.illumination_gradient = r.vignetting = r.noise_sigma = 0;
  r.defocus_sigma_min_mm = r.defocus_sigma_max_mm = 0;
  r.jpeg_quality = 0;
  return o;
}

}  // namespace

TEST_CASE("a photo's marks are the comb's cells and truth; each tile is the photo cut where the gantry stood") {
  const WrittenPhoto written;
  const std::vector<Mark>& marks = written.marks;
  const cv::Mat& photo = written.image;
  const HiveSimulator sim(PhotoOptions(written.png));

  const Comb& comb = sim.comb(0);
  REQUIRE(comb.cells.size() == marks.size());
  for (std::size_t i = 0; i < marks.size(); ++i) CHECK((comb.cells[i].centre_mm - marks[i].px * kPhotoMmPerPx).norm() < 1e-9);

  const auto plans = sim.PlanScans();
  REQUIRE(plans.size() == 2);
  const TileGrid grid = sim.Grid(0);
  CHECK(grid.rows == 4);
  CHECK(grid.cols == 4);
  int cells_seen = 0;
  for (const ScanPlan& plan : plans) {
    REQUIRE(plan.tiles.size() == 16);
    for (int t = 0; t < 16; ++t) {
      const Tile tile = sim.RenderTile(plan, t);
      const auto& truth = *tile.ground_truth;
      // Tile (row, col) stands at (8 + 8 col, 6 + 6 row) mm: its top-left pixel is photo pixel (64 col, 48 row).
      const Eigen::Vector2d top_left_px = (truth.true_camera_position_mm - Eigen::Vector2d(8, 6)) / kPhotoMmPerPx;
      CHECK(top_left_px == Eigen::Vector2d(64 * plan.tiles[t].grid_col, 48 * plan.tiles[t].grid_row));
      const cv::Rect cut(static_cast<int>(top_left_px.x()), static_cast<int>(top_left_px.y()), 128, 96);
      CHECK(cv::norm(tile.image, photo(cut), cv::NORM_INF) == 0);
      // The odometry is off the truth (profile "fixed"), as on a simulated comb.
      CHECK((tile.camera_position_mm - truth.true_camera_position_mm).norm() > 0);

      // Every mark whose centre is in the cut, and no other cell, open or capped from its grey.
      std::map<std::int64_t, const combmap::CellTruth*> by_id;
      for (const auto& c : truth.cells) by_id[c.cell_id] = &c;
      for (std::size_t i = 0; i < marks.size(); ++i) {
        const Eigen::Vector2d in_tile = marks[i].px - top_left_px;
        const bool inside = in_tile.x() >= 0 && in_tile.y() >= 0 && in_tile.x() < 128 && in_tile.y() < 96;
        CHECK(by_id.count(static_cast<std::int64_t>(i)) == (inside ? 1u : 0u));
        if (!inside) continue;
        const combmap::CellTruth& c = *by_id[static_cast<std::int64_t>(i)];
        CHECK((c.centre_px - in_tile).norm() < 1e-9);
        CHECK(c.radius_px == doctest::Approx(18));
        CHECK(c.content == (marks[i].capped ? TrueCellContent::kWorkerCapped : TrueCellContent::kEmpty));
        ++cells_seen;
      }
      CHECK(by_id.size() == truth.cells.size());
    }
  }
  CHECK(cells_seen > 4 * static_cast<int>(marks.size()));  // overlapping tiles see each cell several times
}

TEST_CASE("without surface_mm_per_px the photo's scale is the marked lattice's spacing taken as 5.3 mm") {
  const WrittenPhoto written;
  const std::vector<Mark>& marks = written.marks;
  auto o = PhotoOptions(written.png);
  o.comb.surface_mm_per_px = 0;
  const HiveSimulator sim(o);
  for (std::size_t i = 0; i < marks.size(); ++i) CHECK((sim.comb(0).cells[i].centre_mm - marks[i].px * kPhotoMmPerPx).norm() < 1e-6);
}

TEST_CASE("bees are drawn over the photo and hide the cells under them; the photo's content stays") {
  const WrittenPhoto written;
  const cv::Mat& photo = written.image;
  auto o = PhotoOptions(written.png);
  o.render.bee_coverage = 0.5;
  const HiveSimulator sim(o);
  const auto plans = sim.PlanScans();
  int hidden = 0, bee_pixels = 0;
  double diff_under_bees = 0;
  std::map<std::int64_t, TrueCellContent> content;
  for (const ScanPlan& plan : plans)
    for (int t = 0; t < 16; ++t) {
      TileExtras extras;
      const Tile tile = sim.RenderTile(plan, t, &extras);
      const auto& truth = *tile.ground_truth;
      const Eigen::Vector2d tl = (truth.true_camera_position_mm - Eigen::Vector2d(8, 6)) / kPhotoMmPerPx;
      cv::Mat diff;
      cv::absdiff(tile.image, photo(cv::Rect(static_cast<int>(tl.x()), static_cast<int>(tl.y()), 128, 96)), diff);
      const int n = cv::countNonZero(extras.bee_mask);
      bee_pixels += n;
      if (n > 0) diff_under_bees += cv::mean(diff, extras.bee_mask)[0] * n;
      for (const auto& c : truth.cells) {
        hidden += c.visibility == CellVisibility::kHiddenByBee;
        // A fixed photo: a cell holds the same in every scan.
        const auto [it, fresh] = content.emplace(c.cell_id, c.content);
        if (!fresh) CHECK(it->second == c.content);
        if (c.visibility == CellVisibility::kHiddenByBee) {
          const cv::Point p(static_cast<int>(std::lround(c.centre_px.x())), static_cast<int>(std::lround(c.centre_px.y())));
          CHECK(extras.bee_mask.at<std::uint8_t>(p) != 0);
        }
      }
    }
  CHECK(hidden > 0);
  REQUIRE(bee_pixels > 0);
  CHECK(diff_under_bees / bee_pixels > 10);  // a bee, not the photo, where the mask says so
}

TEST_CASE("a missing or corrupt photo or marks file is refused with its path") {
  const WrittenPhoto written;
  const fs::path& png = written.png;
  const TempDir& dir = written.dir;
  auto check = [](const SimulatorOptions& o, const std::string& path, const char* why) {
    const std::string error = testing::ErrorOf(o);
    CAPTURE(error);
    CHECK(error.find(path) != std::string::npos);
    CHECK(error.find(why) != std::string::npos);
  };
  auto o = PhotoOptions(png);
  CHECK(testing::ErrorOf(o).empty());

  o.comb.surface_image = (dir.path / "absent.png").string();
  check(o, o.comb.surface_image, "no such file");

  const fs::path garbage = dir.path / "garbage.png";
  std::ofstream(garbage) << "not a png";
  o.comb.surface_image = garbage.string();
  check(o, garbage.string(), "cannot be read as an image");

  const fs::path unmarked = dir.path / "unmarked.png";
  fs::copy_file(png, unmarked);
  o.comb.surface_image = unmarked.string();
  check(o, unmarked.string(), "no marked cells");

  std::ofstream(dir.path / "unmarked.json") << "[{\"center_x\": 10, ";
  check(o, (dir.path / "unmarked.json").string(), "not valid JSON");
  std::ofstream(dir.path / "unmarked.json") << "[{\"center_x\": 1000, \"center_y\": 10, \"radius\": 18}]";
  check(o, (dir.path / "unmarked.json").string(), "outside the 320 x 240 px image");

  // COCO-like marks (docs/coco.md) of a photo with a bee on it: category 3 = a cell under a bee.
  const fs::path bee_dir = dir.path / "with_bee";
  fs::create_directories(bee_dir);
  fs::copy_file(png, bee_dir / "comb.png");
  nlohmann::json coco = {{"images", {{{"id", 1}, {"file_name", "comb.png"}}}},
                         {"annotations", {{{"image_id", 1}, {"bbox", {10, 10, 36, 36}}, {"category_id", 1}},
                                          {{"image_id", 1}, {"bbox", {52, 10, 36, 36}}, {"category_id", 3}}}}};
  std::ofstream(bee_dir / "marked_cells.json") << coco.dump();
  o.comb.surface_image = (bee_dir / "comb.png").string();
  check(o, (bee_dir / "marked_cells.json").string(), "under a bee");
  // Category 4 = a cell whose content was not told: the comb's truth needs open or capped.
  coco["annotations"][1]["category_id"] = 4;
  std::ofstream(bee_dir / "marked_cells.json") << coco.dump();
  check(o, (bee_dir / "marked_cells.json").string(), "cell 1 is marked unclear");

  o = PhotoOptions(png);
  o.gantry.num_sides = 2;
  check(o, png.string(), "num_sides");
  o = PhotoOptions(png);
  o.gantry.scan_region_side0_mm = {0, 0, 420, 220};
  check(o, png.string(), "scan_region_side0_mm");
  o = PhotoOptions(png);
  o.render.scale_mm_per_px = 0.05;
  check(o, png.string(), "scale_mm_per_px");
}

TEST_CASE("tiles coarser than the photo show it averaged down") {
  const WrittenPhoto written;
  const cv::Mat& photo = written.image;
  auto o = PhotoOptions(written.png);
  // The photo taken as 0.0625 mm/px (20 x 15 mm), tiles at twice that: 64 x 64 px of 8 x 8 mm, 4 x 2 of them.
  o.comb.surface_mm_per_px = kPhotoMmPerPx / 2;
  o.render.scale_mm_per_px = kPhotoMmPerPx;
  o.render.image_width_px = 64;
  o.render.image_height_px = 64;
  o.gantry.scan_region_side0_mm = {0, 0, 20, 12};
  const HiveSimulator sim(o);
  cv::Mat half;
  cv::resize(photo, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  const ScanPlan plan = sim.PlanScans().front();
  REQUIRE(plan.tiles.size() == 8);
  for (int t : {0, 5, 7}) {
    const Tile tile = sim.RenderTile(plan, t);
    const Eigen::Vector2d tl = (tile.ground_truth->true_camera_position_mm - Eigen::Vector2d(4, 4)) / kPhotoMmPerPx;
    // A tile pixel lies a quarter of its width from the averaged pixels' centres: close, not equal.
    const double mean_diff = cv::norm(tile.image, half(cv::Rect(cvRound(tl.x()), cvRound(tl.y()), 64, 64)), cv::NORM_L1) / (64 * 64);
    CAPTURE(t);
    CHECK(mean_diff < 12);
    CHECK(tile.ground_truth->cells.front().radius_px == doctest::Approx(9));
  }
}
