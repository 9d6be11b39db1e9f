// combmap_bench_map's pipelines: the recording holds the simulator's scans, the replay runs the
// week pipeline's stages unchanged on them, and a PNG recording replayed gives the simulated
// run's map snapshots byte for byte (the replay times the same work, minus the renderer).
#include <doctest/doctest.h>

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>

#include <fmt/format.h>

#include "combmap/recording/manifest.hpp"
#include "combmap/registry.hpp"
#include "combmap/runtime.hpp"
#include "combmap/testing/stage_runner.hpp"
#include "map_bench_pipeline.hpp"

namespace fs = std::filesystem;
using combmap::bench::RecordedScans;
using combmap::bench::RecordPipeline;
using combmap::bench::ReplayPipeline;
using combmap::bench::WeekPipeline;

namespace {

// A 2 x 2-tile patch of world 106 (dev), 2 scans, the initial map from the first.
combmap::PipelineSpec SmallWeek(combmap::Diagnostics* d) {
  return WeekPipeline(COMBMAP_SOURCE_DIR "/pipelines/week.yaml", 2, 1,
                      {"gantry.seed=106", "gantry.scan_region_side0_mm=[110,55,250,135]"}, d);
}

combmap::RunSummary Run(const combmap::PipelineSpec& spec, const fs::path& out) {
  ::setenv("COMBMAP_MODEL_PATH", COMBMAP_SOURCE_DIR "/models", 0);
  combmap::PluginRegistry registry(combmap::PluginRegistry::DefaultSearchPath());
  combmap::Diagnostics d;
  combmap::ValidatePipeline(spec, registry, &d);
  d.ThrowIfAny("test pipeline");
  combmap::RunOptions o;
  o.quiet = true;
  o.output_dir = out;
  return combmap::RunPipeline(spec, registry, o);
}

std::string Bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  REQUIRE_MESSAGE(in, "cannot read " << file);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST_CASE("the record pipeline is the simulator alone writing a folder; the replay keeps every other node") {
  combmap::Diagnostics d;
  const auto week = SmallWeek(&d);
  REQUIRE_MESSAGE(d.empty(), d.ToString());
  const auto record = RecordPipeline(week, "jpg");
  REQUIRE(record.nodes.size() == 2);
  CHECK(record.nodes[0].stage == "gantry.sim");
  CHECK(record.nodes[1].stage == "gantry.record_folder");
  CHECK(record.nodes[1].inputs.at("tile").node == "gantry");
  CHECK(record.nodes[1].params.back().params["folder"].as<std::string>() == "recording");
  CHECK(record.nodes[1].params.back().params["image_format"].as<std::string>() == "jpg");

  const auto replay = ReplayPipeline(week, "/tmp/rec");
  REQUIRE(replay.nodes.size() == week.nodes.size());
  CHECK(replay.FindNode("gantry")->stage == "gantry.folder");
  REQUIRE(replay.FindNode("gantry")->params.size() == 1);  // none of the simulator's
  CHECK(replay.FindNode("gantry")->params[0].params["manifest"].as<std::string>() == "/tmp/rec/recording/manifest.csv");
  for (std::size_t i = 1; i < week.nodes.size(); ++i) {
    CHECK(replay.nodes[i].id == week.nodes[i].id);
    CHECK(replay.nodes[i].stage == week.nodes[i].stage);
    CHECK(replay.nodes[i].params.size() == week.nodes[i].params.size());
  }
}

TEST_CASE("a recording's scans are counted from its manifest; a header without a column or a broken row is an error naming it") {
  combmap::testing::TempDir dir;
  fs::create_directories(dir.path() / "recording");
  const fs::path manifest = dir.path() / "recording" / "manifest.csv";
  const auto row = [](std::int64_t scan, int tile) {
    combmap::recording::ManifestRow r;
    r.scan_id = scan;
    r.tile_index = tile;
    r.scale_mm_per_px = 0.067;
    r.path = fmt::format("scan_{}/tile_{}.png", scan, tile);
    return combmap::recording::ManifestRowLine(r, 0);
  };
  const std::string header = combmap::recording::ManifestHeaderLine();
  std::ofstream(manifest) << header << row(0, 0) << row(0, 1) << "\n" << row(3, 0);
  CHECK(RecordedScans(dir.path()) == 2);
  std::ofstream(manifest) << header.substr(header.find(',') + 1) << "0,0,0,0,0,0,0,0.067,a.png\n";  // no scan column
  CHECK_THROWS_WITH(RecordedScans(dir.path()), doctest::Contains("recording/manifest.csv:1: the header has no column 'scan'"));
  std::ofstream(manifest) << header << row(0, 0) << "0,0,zero\n";
  CHECK_THROWS_WITH(RecordedScans(dir.path()), doctest::Contains("recording/manifest.csv:3: 3 fields"));
  CHECK_THROWS_WITH(RecordedScans(dir.path() / "none"), doctest::Contains("none/recording/manifest.csv"));
}

TEST_CASE("a PNG recording replayed gives the simulated run's maps byte for byte") {
  combmap::Diagnostics d;
  const auto week = SmallWeek(&d);
  REQUIRE_MESSAGE(d.empty(), d.ToString());
  combmap::testing::TempDir dir;
  const fs::path recording = dir.path() / "recorded";
  REQUIRE(Run(RecordPipeline(week, "png"), recording).status == "ok");
  CHECK(RecordedScans(recording) == 2);
  const auto simulated = Run(week, dir.path() / "simulated");
  const auto replayed = Run(ReplayPipeline(week, recording), dir.path() / "replayed");
  REQUIRE(simulated.status == "ok");
  REQUIRE(replayed.status == "ok");
  CHECK(replayed.messages_done == simulated.messages_done);
  int snapshots = 0;
  for (const auto& e : fs::directory_iterator(dir.path() / "simulated" / "map")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("scan_", 0) != 0 || e.path().extension() != ".cmap") continue;
    ++snapshots;
    INFO(name);
    CHECK(Bytes(e.path()) == Bytes(dir.path() / "replayed" / "map" / name));
  }
  CHECK(snapshots == 2);
}
