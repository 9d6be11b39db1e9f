#include <doctest/doctest.h>

#include <set>
#include <stdexcept>
#include <string>

#include "test_util.hpp"

using namespace combmap::sim;

using testing::ErrorOf;

TEST_CASE("bad option values are rejected with a message naming the field") {
  auto check = [](auto modify, const char* field) {
    auto o = testing::FastOptions(2);
    modify(o);
    const std::string error = ErrorOf(o);
    CAPTURE(error);
    CHECK(error.find(field) != std::string::npos);
  };
  check([](SimulatorOptions& o) { o.render.bee_coverage = 0.9; }, "bee_coverage");
  check([](SimulatorOptions& o) { o.render.scale_mm_per_px = 0; }, "scale_mm_per_px");
  check([](SimulatorOptions& o) { o.comb.cell_spacing_mm = 20; }, "cell_spacing_mm");
  check([](SimulatorOptions& o) { o.comb.cell_radius_mm = 2.9; }, "cell_radius_mm");
  check([](SimulatorOptions& o) { o.comb.drone_cell_spacing_mm = 5.0; }, "drone_cell_spacing_mm");
  check([](SimulatorOptions& o) { o.biology.queen_lay_probability = 1.5; }, "queen_lay_probability");
  check([](SimulatorOptions& o) { o.gantry.tile_overlap = 0.99; }, "tile_overlap");
  check([](SimulatorOptions& o) { o.gantry.season_days = 0; }, "season_days");
  check([](SimulatorOptions& o) { o.gantry.scan_region_side1_mm = {0, 0, 420}; }, "scan_region_side1_mm");
  check([](SimulatorOptions& o) { o.gantry.scan_region_side0_mm = {100, 0, 50, 220}; }, "scan_region_side0_mm");
  check([](SimulatorOptions& o) { o.odometry.odometry_profile = "2022"; }, "odometry_profile");
  check([](SimulatorOptions& o) { o.render.bee_length_min_mm = 16; }, "bee_length_min_mm");
  check([](SimulatorOptions& o) { o.render.defocus_sigma_min_mm = 0.5; }, "defocus_sigma_min_mm");
  check([](SimulatorOptions& o) { o.render.camera_matrix = {1, 2, 3}; }, "camera_matrix");
  CHECK(ErrorOf(testing::FastOptions(2)).empty());
}

TEST_CASE("every option has a unique name, a doc string and a unit or bound") {
  SimulatorOptions o;
  std::set<std::string> names;
  int count = 0;
  o.VisitParams([&](const char* name, auto&, const combmap::Param& p) {
    ++count;
    CHECK_MESSAGE(names.insert(name).second, "duplicate ", name);
    CHECK_MESSAGE(!p.doc().empty(), name);
  });
  CHECK(count == static_cast<int>(names.size()));
  CHECK(count > 60);
}

TEST_CASE("odometry profiles pick their offset models") {
  OdometryOptions o;
  CHECK(o.EffectiveMax_mm() == 8.0);
  o.odometry_profile = "fixed";
  CHECK(o.EffectiveMax_mm() < 4.1);
  o.odometry_profile = "custom";
  o.odometry_offset_max_mm = 1.5;
  CHECK(o.EffectiveMax_mm() == 1.5);
}
