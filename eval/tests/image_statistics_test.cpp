// The calibration statistics recover known rendering settings (issue 15, Tests: "the calibration
// statistics computed on a rendered tile match a known rendering setting"): sensor noise, defocus
// blur, vignetting, JPEG and bee coverage, each set in RenderOptions with every other camera
// effect off; and bad input is refused naming the file or the image.
#include "combmap/eval/image_statistics.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "combmap/diagnostics.hpp"
#include "combmap/options_yaml.hpp"
#include "combmap/sim/simulator.hpp"
#include "combmap/sim/small_world.hpp"

namespace eval = combmap::eval;
namespace sim = combmap::sim;

namespace {

// A clean camera over the brood nest (open cells, some capped): 960 x 720 px at 0.05 mm/px, no
// bees, no gain, gradient, vignetting, noise, blur or JPEG unless the test sets it.
sim::SimulatorOptions CleanCamera() {
  auto o = sim::SmallWorld({150, 80, 270, 160});
  o.seed = 11;
  auto& r = o.render;
  r.image_width_px = 960, r.image_height_px = 720, r.scale_mm_per_px = 0.05;
  r.bee_coverage = 0, r.exposure_jitter = 0, r.illumination_gradient = 0, r.vignetting = 0, r.noise_sigma = 0;
  r.defocus_sigma_min_mm = r.defocus_sigma_max_mm = 0, r.jpeg_quality = 0;
  return o;
}

eval::ImageStatistics Measure(const sim::SimulatorOptions& o, int tile_index = 1) {
  const sim::HiveSimulator simulator(o);
  const auto plan = simulator.PlanScans().front();
  sim::TileExtras extras;
  const auto tile = simulator.RenderTile(plan, tile_index, &extras);
  return eval::MeasureImageStatistics(eval::CalibrationImageOf(tile, extras.bee_mask, "test tile"));
}

// `after` is darker than `before` by more than `at_least` and less than `at_most` grey levels.
void CheckDarkerBy(double before, double after, double at_least, double at_most) {
  CAPTURE(before);
  CAPTURE(after);
  CHECK(before - after > at_least);
  CHECK(before - after < at_most);
}

struct TempDir {
  std::filesystem::path path;
  TempDir() : path(std::filesystem::temp_directory_path() / ("combmap_image_statistics_test_" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

}  // namespace

TEST_CASE("the noise sigma is the rendering's noise_sigma") {
  for (double sigma : {3.0, 8.0}) {
    auto o = CleanCamera();
    o.render.noise_sigma = sigma;
    o.render.defocus_sigma_min_mm = o.render.defocus_sigma_max_mm = 0.05;  // the interiors as smooth as the default's
    const auto s = Measure(o);
    REQUIRE(s.noise_sigma);
    CAPTURE(sigma);
    CHECK(std::abs(*s.noise_sigma - sigma) < 0.1 * sigma);
  }
  const auto clean = Measure(CleanCamera());
  REQUIRE(clean.noise_sigma);
  CHECK(*clean.noise_sigma < 1.0);
}

TEST_CASE("the edge sigma is the defocus blur") {
  std::vector<double> widths;
  // 1, 2 and 3 px; at 3 px the blur is 0.3 of the wall's width and the fit, which stops in the
  // wall's middle, sees less of the rise.
  for (const auto& [blur_mm, tolerance] : {std::pair{0.05, 0.1}, std::pair{0.10, 0.1}, std::pair{0.15, 0.15}}) {
    auto o = CleanCamera();
    o.render.defocus_sigma_min_mm = o.render.defocus_sigma_max_mm = blur_mm;
    const auto s = Measure(o);
    REQUIRE(s.blur_sigma_mm);
    REQUIRE(s.edge_width_mm);
    CAPTURE(blur_mm);
    CAPTURE(*s.blur_sigma_mm);
    CHECK(s.edges >= 50);
    CHECK(std::abs(*s.blur_sigma_mm - blur_mm) < tolerance * blur_mm);
    widths.push_back(*s.edge_width_mm);
  }
  // The 10-90 % width includes the interior's shading up to the wall: it grows with the blur.
  CHECK(widths[0] < widths[1]);
  CHECK(widths[1] < widths[2]);
}

TEST_CASE("the illumination falloff is the rendering's vignetting") {
  // The same tile without and with vignetting: the wax's own large-scale texture and the content
  // shift the fitted wall level a little (corners / centre 1.07 without vignetting), the ratio of
  // the two is the vignetting's 1 - v.
  auto o = CleanCamera();
  const auto flat = Measure(o);
  o.render.vignetting = 0.3;
  const auto vignetted = Measure(o);
  REQUIRE(flat.illumination_corner_ratio);
  REQUIRE(vignetted.illumination_corner_ratio);
  CHECK(std::abs(*flat.illumination_corner_ratio - 1) < 0.1);
  CHECK(std::abs(*vignetted.illumination_corner_ratio / *flat.illumination_corner_ratio - 0.7) < 0.03);
}

TEST_CASE("the lattice shrinks towards the corners with the lens distortion") {
  // The Scanning Bee camera's plumb-bob model (the defaults), for the full 1920 x 1080 image.
  auto o = CleanCamera();
  o.render.image_width_px = 1920, o.render.image_height_px = 1080, o.render.scale_mm_per_px = 0.067;
  const auto flat = Measure(o);
  o.render.lens_distortion = true;
  const auto barrel = Measure(o);
  REQUIRE(flat.spacing_corner_ratio);
  REQUIRE(barrel.spacing_corner_ratio);
  CHECK(std::abs(*flat.spacing_corner_ratio - 1) < 0.02);
  CHECK(*barrel.spacing_corner_ratio < 0.95);
}

TEST_CASE("JPEG blockiness appears with the JPEG round trip") {
  auto o = CleanCamera();
  o.render.noise_sigma = 3;
  const double none = Measure(o).jpeg_blockiness;
  o.render.jpeg_quality = 40;
  const double jpeg = Measure(o).jpeg_blockiness;
  CHECK(std::abs(none - 1) < 0.03);
  CHECK(jpeg > 1.1);
}

TEST_CASE("the open interiors are darker than the walls and the cappings between; bees cover what the mask says") {
  auto o = CleanCamera();
  const auto s = Measure(o);
  CHECK(s.cells_open > 20);
  REQUIRE(s.wall_open_ratio);
  CHECK(*s.wall_open_ratio > 1.5);
  CHECK(std::abs(s.spacing_mm - 5.3) < 0.2);
  REQUIRE(s.bee_pixel_share);
  CHECK(*s.bee_pixel_share == 0);
  CHECK(*s.bee_cell_share == 0);
  o.render.bee_coverage = 0.4;
  const auto b = Measure(o);
  REQUIRE(b.bee_pixel_share);
  REQUIRE(b.bee_cell_share);
  CHECK(*b.bee_pixel_share > 0.1);
  CHECK(b.bee.n > 100);  // bee pixels where they hide a cell
  REQUIRE(b.bee_normalised);
  CHECK(!s.bee_normalised);
  // A cell is under a bee when a body covers its centre: the shares agree roughly.
  CHECK(std::abs(*b.bee_cell_share - *b.bee_pixel_share) < 0.35 * *b.bee_pixel_share);
}

TEST_CASE("the look options move what they name: bees darker, no sheen, cappings shifted and spread") {
  auto o = CleanCamera();
  o.render.bee_coverage = 0.4;
  const auto bees = Measure(o);
  o.render.bee_level_shift = -40;
  const auto dark_bees = Measure(o);
  // The shift moves the bodies; softening mixes in some comb and the wings keep their own grey.
  CheckDarkerBy(bees.bee.median, dark_bees.bee.median, 20, 45);

  o = CleanCamera();
  const auto plain = Measure(o);
  o.render.larva_level = 120, o.render.nectar_glints = false;
  const auto matt = Measure(o);
  REQUIRE(plain.sheen_share);
  REQUIRE(matt.sheen_share);
  CAPTURE(*plain.sheen_share);
  CAPTURE(*matt.sheen_share);
  CHECK(*plain.sheen_share > 0.01);  // the default's bright larvae
  CHECK(*matt.sheen_share < 0.5 * *plain.sheen_share);

  o = CleanCamera();
  o.render.capping_level_shift = -30;
  const auto darker_caps = Measure(o);
  CheckDarkerBy(plain.capping.median, darker_caps.capping.median, 20, 35);
  REQUIRE(plain.capping_wall_ratio);
  REQUIRE(darker_caps.capping_wall_ratio);
  CHECK(*darker_caps.capping_wall_ratio < *plain.capping_wall_ratio - 0.1);
  o = CleanCamera();
  o.render.capping_level_jitter = 25;  // per cell: the spread between cells adds to the one within
  const auto spread_caps = Measure(o);
  CAPTURE(plain.capping.iqr);
  CAPTURE(spread_caps.capping.iqr);
  CAPTURE(spread_caps.capping.median);
  CHECK(spread_caps.capping.iqr > plain.capping.iqr + 8);
}

TEST_CASE("the measured look's file is a valid set of simulator parameters") {
  const std::string file = COMBMAP_SOURCE_DIR "/config/sim_look_scanning_bee.yaml";
  sim::SimulatorOptions o;
  combmap::Diagnostics d;
  combmap::LoadOptions(YAML::LoadFile(file), file, "simulator", &o, &d);
  CHECK_MESSAGE(d.empty(), d.ToString());
  CHECK(o.render.bee_level_shift < 0);
  CHECK(o.render.lens_distortion);
}

TEST_CASE("bad input is refused naming the file or the image") {
  TempDir dir;
  const auto image = dir.path / "comb_without_marks.png";
  cv::imwrite(image.string(), cv::Mat(64, 64, CV_8U, cv::Scalar(128)));
  try {
    (void)eval::CalibrationImageOf(eval::ReadMarkedImage(image));
    FAIL("an image without marks was accepted");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()).find("comb_without_marks.png") != std::string::npos);
  }
  eval::CalibrationImage bare;
  bare.name = "bare.png";
  bare.grey = cv::Mat(64, 64, CV_8U, cv::Scalar(128));
  bare.scale_mm_per_px = 0.05;
  CHECK_THROWS_WITH_AS(eval::MeasureImageStatistics(bare), doctest::Contains("bare.png"), std::invalid_argument);
  combmap::Tile real_tile;  // a tile from a camera: no truth to measure against
  CHECK_THROWS_WITH_AS(eval::CalibrationImageOf(real_tile, {}, "camera tile"), doctest::Contains("camera tile"), std::invalid_argument);
  eval::ImageStatisticsOptions bad;
  bad.band_max_cycles_per_mm = 0.5;
  std::string error;
  CHECK(!bad.IsValid(&error));
  CHECK(error.find("band_max_cycles_per_mm") != std::string::npos);
}
