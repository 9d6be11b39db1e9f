// Tests of the example plugin: what docs/writing-a-plugin.md shows a plugin author doing.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <fstream>

#include "combmap/testing/conformance.hpp"
#include "dark_spots.hpp"
#include "synthetic_tiles.hpp"

using combmap::Packet;
using combmap::Tile;
using combmap::testing::StageRunner;

namespace {
std::vector<Tile> SyntheticTiles(int tiles, const std::string& params = "") {
  StageRunner source("example.synthetic_tiles", params.empty() ? "{scans: 1, tiles_per_scan: " + std::to_string(tiles) + "}" : params);
  std::vector<Tile> out;
  for (const auto& item : source.Drain()) {
    if (const auto* t = item.Get<Tile>("tile")) out.push_back(*t);
  }
  return out;
}
}  // namespace

TEST_CASE("example.synthetic_tiles emits tiles then an end of scan, per scan") {
  StageRunner source("example.synthetic_tiles", "{scans: 2, tiles_per_scan: 3}");
  const auto items = source.Drain();
  REQUIRE(items.size() == 8);
  CHECK(items[3].boundary.has_value());
  CHECK(items[3].boundary->scan_id == 0);
  CHECK(items[7].boundary->scan_id == 1);
  CHECK(items[4].Get<Tile>("tile")->scan_id == 1);
}

TEST_CASE("example.dark_spots finds the cells of a synthetic tile at their spacing") {
  const auto tiles = SyntheticTiles(1);
  StageRunner spots("example.dark_spots");
  const auto out = spots.Process(tiles[0].key(), {{"tile", Packet::Make(tiles[0])}});
  const auto* d = out.Get<combmap::Detections>("detections");
  REQUIRE(d != nullptr);
  // 640 x 360 px at 0.067 mm/px is 42.9 x 24.1 mm: about 8 x 5.3 lattice rows of 5.3 mm cells.
  CHECK(d->cells.size() > 30);
  int full = 0;
  for (const auto& c : d->cells) {
    if (c.detection_class != combmap::DetectionClass::kFullyVisible) continue;  // cut by the border
    ++full;
    CHECK(c.radius_px * 0.067 == doctest::Approx(0.42 * 5.3).epsilon(0.1));
  }
  CHECK(full > 0);
}

TEST_CASE("example.dark_spots rejects a radius range that is empty, naming both fields") {
  CHECK_THROWS_WITH_AS(StageRunner("example.dark_spots", "{min_radius_mm: 3, max_radius_mm: 2}"),
                       doctest::Contains("max_radius_mm = 2 must be greater than min_radius_mm = 3"),
                       combmap::ValidationError);
}

TEST_CASE("example.count_csv writes one row per tile") {
  const auto tiles = SyntheticTiles(2);
  combmap::testing::TempDir dir;
  {
    StageRunner spots("example.dark_spots");
    StageRunner counts("example.count_csv", "", {}, dir.path());
    for (const auto& t : tiles) {
      auto d = spots.Process(t.key(), {{"tile", Packet::Make(t)}});
      counts.Process(t.key(), {{"detections", d.by_port["detections"]}});
    }
    counts.Close();
    CHECK(counts.metrics().Snapshot().at("tiles").value == 2);
  }
  std::ifstream csv(dir.path() / "spot_counts.csv");
  std::string line;
  int rows = 0;
  while (std::getline(csv, line)) ++rows;
  CHECK(rows == 3);
}

TEST_CASE("the example stages conform") {
  combmap::testing::ConformanceSpec source;
  source.stage = "example.synthetic_tiles";
  source.params_yaml = "{scans: 1, tiles_per_scan: 2}";
  source.bad_params = {{"{scale_mm_per_px: 0}", "scale_mm_per_px"}, {"{scans: -1}", "scans"}};
  COMBMAP_CHECK_CONFORMANCE(source);

  combmap::testing::ConformanceSpec spots;
  spots.stage = "example.dark_spots";
  spots.bad_params = {{"{threshold: 300}", "threshold"}, {"{min_radius_mm: abc}", "min_radius_mm"}};
  spots.make_inputs = [](std::uint64_t seed) {
    std::vector<combmap::testing::InputSet> inputs;
    for (const auto& t : SyntheticTiles(2, "{scans: 1, tiles_per_scan: 2, seed: " + std::to_string(seed) + "}"))
      inputs.push_back({{"tile", {Packet::Make(t)}}});
    return inputs;
  };
  spots.make_empty_input = [] { return combmap::testing::InputSet{{"tile", {Packet::Make(Tile{})}}}; };
  COMBMAP_CHECK_CONFORMANCE(spots);
}
