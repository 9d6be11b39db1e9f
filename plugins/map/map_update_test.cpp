// map.update through the stage runner: what it emits, what it writes, and resuming.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <fmt/format.h>

#include "combmap/map_io.hpp"
#include "combmap/season_time.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/stage_runner.hpp"
#include "map_test_world.hpp"
#include "map_update.hpp"

using combmap::CellClasses;
using combmap::CellDescriptors;
using combmap::CombMap;
using combmap::Detections;
using combmap::Packet;
using combmap::ScanBoundary;
using combmap::Tile;
using combmap::TilePosition;
using combmap::TilePositions;
using combmap::testing::StageRunner;

namespace {

constexpr double kScale = 0.05;  // mm per px: a 50 x 30 mm footprint is 1000 x 600 px

// The stage's inputs for one synthetic tile; with a world, the tile's image is what the camera
// truly sees (so the map can correlate images), else plain grey.
std::map<std::string, Packet> InputsOf(const combmap::map::TileCells& t, int side = 0,
                                       combmap::map::testing::World* world = nullptr) {
  Tile tile;
  tile.scan_id = t.key.scan;
  tile.tile_index = t.key.tile;
  tile.side = side;
  tile.time_days = t.time_days;
  tile.camera_position_mm = t.odometry_position_mm;
  tile.scale_mm_per_px = kScale;
  if (world) {
    cv::resize(world->ImageAt(world->tile_centres_mm[t.key.tile], 4 * kScale), tile.image,
               cv::Size(static_cast<int>(t.footprint_mm.x() / kScale), static_cast<int>(t.footprint_mm.y() / kScale)));
  } else {
    tile.image = cv::Mat(static_cast<int>(t.footprint_mm.y() / kScale), static_cast<int>(t.footprint_mm.x() / kScale),
                         CV_8UC1, cv::Scalar(128));
  }
  Detections d;
  d.key = t.key;
  d.scale_mm_per_px = kScale;
  for (std::size_t i = 0; i < t.size(); ++i) {
    combmap::Detection det;
    det.centre_px = tile.HiveToPixel_px(t.centres_mm[i]);
    det.radius_px = t.radii_mm[i] / kScale;
    det.box_px = {det.centre_px.x() - det.radius_px, det.centre_px.y() - det.radius_px, 2 * det.radius_px, 2 * det.radius_px};
    d.cells.push_back(det);
  }
  return {{"tile", Packet::Make(tile)},
          {"detections", Packet::Make(d)},
          {"descriptors", Packet::Make(CellDescriptors{t.key, t.descriptors})},
          {"classes", Packet::Make(CellClasses{t.key, t.probabilities})}};
}

struct Run {
  std::vector<combmap::testing::Emitted> scan_ends;
  int positions_per_tile = 0;
};

Run Feed(StageRunner& runner, combmap::map::testing::World& w, int first, int count) {
  Run r;
  for (int s = first; s < first + count; ++s) {
    for (const auto& t : w.Scan(s, s * 0.5)) {
      const auto out = runner.Process(t.key, InputsOf(t, 0, &w));
      r.positions_per_tile += static_cast<int>(out.Count("positions"));
    }
    ScanBoundary b;
    b.scan_id = s;
    b.time_days = s * 0.5;
    b.tiles_emitted = 9;
    r.scan_ends.push_back(runner.EndOfScan(b));
  }
  return r;
}

}  // namespace

TEST_CASE("map.update conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "map.update";
  spec.params_yaml = "{initial_scans: 1}";
  spec.bad_params = {{"{initial_scans: 0}", "initial_scans"},
                     {"{update_criterion: nearest}", "update_criterion"},
                     {"{g_threshold_mm: -1}", "g_threshold_mm"},
                     {"{descriptor_memory: 1.5}", "descriptor_memory"}};
  spec.make_inputs = [](std::uint64_t seed) {
    combmap::map::testing::World w;
    w.rng.seed(seed);
    std::vector<combmap::testing::InputSet> in;
    for (const auto& t : w.Scan(0, 0)) {
      combmap::testing::InputSet set;
      for (auto& [port, packet] : InputsOf(t)) set[port] = {packet};
      in.push_back(set);
    }
    return in;
  };
  COMBMAP_CHECK_CONFORMANCE(spec);
}

TEST_CASE("map.counts conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "map.counts";
  spec.params_yaml = "{samples: 100, plot: false}";
  spec.bad_params = {{"{samples: 0}", "samples"}, {"{cell_pitch_mm: 0}", "cell_pitch_mm"}, {"{file: ../x.csv}", "file"}};
  spec.make_inputs = [](std::uint64_t seed) {
    CombMap m;
    m.last_scan_id = static_cast<std::int64_t>(seed % 5);
    for (int i = 0; i < 20; ++i) {
      combmap::Cell c;
      c.class_probabilities[i % 7] = 1;
      m.cells.push_back(c);
    }
    return std::vector<combmap::testing::InputSet>{{{"map", {Packet::Make(m)}}}};
  };
  COMBMAP_CHECK_CONFORMANCE(spec);
}

TEST_CASE("map.update emits the map after each scan once M_0 exists, and writes its history") {
  combmap::map::testing::World w;
  w.odometry_error_mm = 2.0;
  StageRunner runner("map.update", "{initial_scans: 2, forecast_days: 3}", {}, {}, combmap::ParseIsoUtc("2026-05-01T00:00:00Z"));
  const Run r = Feed(runner, w, 0, 4);
  CHECK(r.scan_ends[0].Count("map") == 0);  // still buffering
  REQUIRE(r.scan_ends[1].Count("map") == 1);
  // The last initial scan's tiles' registered positions, then every later scan's.
  REQUIRE(r.scan_ends[1].Count("positions") == 1);
  CHECK(r.scan_ends[1].Get<TilePositions>("positions")->tiles.size() == 9);
  CHECK(r.scan_ends[1].Get<TilePositions>("positions")->scan_id == 1);
  CHECK(r.positions_per_tile == 0);  // positions wait for the end of their scan
  for (int s = 2; s <= 3; ++s) {
    const TilePositions* positions = r.scan_ends[s].Get<TilePositions>("positions");
    REQUIRE(positions);
    CHECK(positions->tiles.size() == 9);
    CHECK(r.scan_ends[s].Count("registration") == 9);
    for (const TilePosition& t : positions->tiles) CHECK(t.key.scan == s);
  }
  const CombMap* m = r.scan_ends[3].Get<CombMap>("map");
  const CombMap* f = r.scan_ends[3].Get<CombMap>("forecast");
  REQUIRE(m);
  REQUIRE(f);
  CHECK(f->time_days == doctest::Approx(m->time_days + 3));
  CHECK(m->cells.size() > 100);
  const auto dir = runner.output_dir() / "map";
  for (int s = 1; s <= 3; ++s) CHECK(std::filesystem::exists(dir / fmt::format("scan_{:06d}.cmap", s)));
  const CombMap latest = combmap::ReadMapFile(dir / "latest.cmap");
  CHECK(latest.cells.size() == m->cells.size());
  CHECK(latest.last_scan_id == 3);
  CHECK(combmap::FindMapSnapshot(dir, 1.0) == dir / "scan_000002.cmap");
  // Scan s is at s * 0.5 days (Feed): the diagnostics say scan 3's time, 1.5 days after the epoch.
  const auto scan3 = nlohmann::json::parse(std::ifstream(dir / "scan_000003.diagnostics.json"));
  CHECK(scan3["time_days"] == 1.5);
  CHECK(scan3["time_utc"] == "2026-05-02T12:00:00.000Z");
  runner.EndOfStream();
  CHECK(std::filesystem::exists(runner.output_dir() / "map_diagnostics.md"));
  const auto end = nlohmann::json::parse(std::ifstream(runner.output_dir() / "map_diagnostics.json"));
  CHECK(end["time_utc"] == "2026-05-02T12:00:00.000Z");
}

TEST_CASE("map.update resumes from its last snapshot, or an earlier one, and ends with the uninterrupted map") {
  // The 50 x 30 mm test tiles leave enough overlap for a +-5 mm image search.
  const char* kParams = "{initial_scans: 2, scan_offset_search_mm: 5}";
  // `combmap run --resume` goes back to the earliest scan every resumable stage saved: the map's
  // last one, or an earlier one when another stage was behind.
  for (const std::int64_t resume_after : {3, 2}) {
    CAPTURE(resume_after);
    combmap::testing::TempDir straight_dir, resumed_dir;
    combmap::map::testing::World w1, w2;
    {
      StageRunner straight("map.update", kParams, {}, straight_dir.path());
      Feed(straight, w1, 0, 5);
      straight.Close();
    }
    {
      StageRunner interrupted("map.update", kParams, {}, resumed_dir.path());
      Feed(interrupted, w2, 0, 4);
      // The "crash" comes half-way through scan 4: some tiles were merged, the scan never ended.
      auto tiles = w2.Scan(4, 2.0);
      for (int j = 0; j < 4; ++j) interrupted.Process(tiles[j].key, InputsOf(tiles[j], 0, &w2));
    }
    combmap::map::testing::World w3;  // replays the same scans from the start
    StageRunner resumed("map.update", kParams, {}, resumed_dir.path());
    auto& stage = resumed.stage();
    REQUIRE(stage.Resumable());
    REQUIRE(stage.CheckpointedScan() == std::optional<std::int64_t>(3));
    stage.RestoreCheckpoint(resume_after);
    for (int s = 0; s <= resume_after; ++s) w3.Scan(s, s * 0.5);  // the source skips what the map holds
    Feed(resumed, w3, static_cast<int>(resume_after) + 1, 4 - static_cast<int>(resume_after));
    const CombMap a = combmap::ReadMapFile(straight_dir.path() / "map" / "latest.cmap");
    const CombMap b = combmap::ReadMapFile(resumed_dir.path() / "map" / "latest.cmap");
    // The first scan after the resume was correlated with the reference images saved with the
    // resume point, not with those of a later scan of the interrupted run.
    const auto next = fmt::format("scan_{:06d}.diagnostics.json", resume_after + 1);
    std::ifstream diag(resumed_dir.path() / "map" / next);
    const std::string text((std::istreambuf_iterator<char>(diag)), std::istreambuf_iterator<char>());
    CHECK(text.find("\"scan_offset_from\": \"images\"") != std::string::npos);
    // Reference images are kept for the last three scans only.
    CHECK(std::filesystem::exists(resumed_dir.path() / "map" / "scan_000004.references.bin"));
    CHECK_FALSE(std::filesystem::exists(resumed_dir.path() / "map" / "scan_000001.references.bin"));
    REQUIRE(a.cells.size() == b.cells.size());
    for (std::size_t i = 0; i < a.cells.size(); ++i) {
      CHECK(a.cells[i].id == b.cells[i].id);
      CHECK(a.cells[i].position_mm == b.cells[i].position_mm);
    }
  }
}

TEST_CASE("map.update keeps no tile image once the tile's call returns (a scan holds thumbnails, not images)") {
  combmap::map::testing::World w;
  StageRunner runner("map.update", "{initial_scans: 1}");
  std::vector<cv::Mat> images;
  for (int s = 0; s < 2; ++s) {
    for (const auto& t : w.Scan(s, s * 0.5)) {
      auto inputs = InputsOf(t, 0, &w);
      images.push_back(inputs.at("tile").Get<Tile>()->image);
      runner.Process(t.key, inputs);
    }
    // Every image of the scan so far is held by `images` alone.
    for (const cv::Mat& image : images) CHECK(image.u->refcount == 1);
    ScanBoundary b;
    b.scan_id = s;
    b.time_days = s * 0.5;
    b.tiles_emitted = 9;
    CHECK(runner.EndOfScan(b).Count("positions") == 1);
  }
}

TEST_CASE("map.update refuses tiles of a second side") {
  combmap::map::testing::World w;
  StageRunner runner("map.update", "{initial_scans: 2}");
  const auto tiles = w.Scan(0, 0);
  runner.Process(tiles[0].key, InputsOf(tiles[0], 0));
  CHECK_THROWS_WITH(runner.Process(tiles[1].key, InputsOf(tiles[1], 1)), doctest::Contains("one side"));
}
