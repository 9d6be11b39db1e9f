#pragma once
// Test support shared by folder_test.cpp, rosbag_test.cpp and ros_live_test.cpp: a small simulated recording, and
// comparisons of tile streams field by field and pixel by pixel.

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "combmap/runtime.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/recording/manifest.hpp"

namespace combmap::gantry::testing {

// Two scans of side 0 (ids 0 and 2: side 1 is scanned in between) of 4 x 3 tiles, 320 x 240 px.
inline const char* kSimParams =
    "{side: 0, max_scans: 2, season_days: 1, image_width_px: 320, image_height_px: 240, tile_overlap: 0.2, "
    "scan_region_side0_mm: [0, 0, 60, 40], missing_tile_probability: 0, bee_coverage: 0.1}";

// What a source emitted: its tiles and its ends of scan, in order.
struct Stream {
  std::vector<Tile> tiles;
  std::vector<ScanBoundary> boundaries;
  std::vector<std::string> order;  // "t" or "b" per item, to compare interleaving
};

inline Stream Collect(const std::vector<combmap::testing::Emitted>& items) {
  Stream s;
  for (const auto& item : items) {
    if (item.boundary) {
      s.boundaries.push_back(*item.boundary);
      s.order.push_back("b");
    } else {
      const Tile* t = item.Get<Tile>("tile");
      REQUIRE(t != nullptr);
      s.tiles.push_back(*t);
      s.order.push_back("t");
    }
  }
  return s;
}

// `season_epoch_unix_s`: the pipeline's season_epoch the stage runs under (default the Unix epoch).
inline Stream Drain(const std::string& stage, const std::string& params,
                    std::map<std::string, double>* metrics = nullptr, double season_epoch_unix_s = 0) {
  combmap::testing::StageRunner runner(stage, params, {}, {}, season_epoch_unix_s);
  Stream s = Collect(runner.Drain());
  if (metrics) {
    for (const auto& [name, m] : runner.metrics().Snapshot()) (*metrics)[name] = m.value;
  }
  return s;
}

// Records the simulator's scans with gantry.record_folder into out_dir/folder; returns what the
// simulator emitted.
inline Stream RecordSimulatedScans(const std::filesystem::path& out_dir, const std::string& folder = "rec",
                                   const std::string& format = "png", const std::string& sim_params = kSimParams) {
  combmap::testing::StageRunner sim("gantry.sim", sim_params);
  combmap::testing::StageRunner rec("gantry.record_folder", "{folder: " + folder + ", image_format: " + format + "}", {},
                                    out_dir);
  const auto items = sim.Drain();
  for (const auto& item : items) {
    if (item.boundary) {
      rec.EndOfScan(*item.boundary);
    } else {
      const Tile* t = item.Get<Tile>("tile");
      REQUIRE(t != nullptr);
      rec.Process(t->key(), std::map<std::string, Packet>{{"tile", item.by_port.at("tile").front()}});
    }
  }
  rec.EndOfStream();
  rec.Close();
  return Collect(items);
}

// Runs a pipeline given as YAML text into output_dir (no run files); requires that it succeeds.
inline combmap::RunSummary RunPipelineText(const std::string& yaml, const std::filesystem::path& output_dir) {
  combmap::Diagnostics d;
  const auto spec = combmap::ParsePipelineText(yaml, "<test pipeline>", &d);
  combmap::PluginRegistry registry;
  combmap::ValidatePipeline(spec, registry, &d);
  REQUIRE_MESSAGE(d.empty(), d.ToString());
  combmap::RunOptions options;
  options.output_dir = output_dir;
  options.quiet = true;
  options.write_files = false;
  auto summary = combmap::RunPipeline(spec, registry, options);
  REQUIRE_MESSAGE(summary.status == "ok", (summary.error ? summary.error->ToString() : summary.status));
  return summary;
}

// The same two stages `combmap recording to-bag` runs: gantry.folder into gantry.record_rosbag,
// in a pipeline whose season_epoch is `season_epoch` (the bag's stamps are epoch + time_days).
inline void ConvertFolderToBag(const std::filesystem::path& manifest, const std::filesystem::path& bag, const std::string& recorder_params,
                               const std::string& season_epoch = "1970-01-01T00:00:00Z") {
  const std::string yaml = "version: 1\nseason_epoch: " + season_epoch + "\nnodes:\n"
                           "  - id: recording\n    stage: gantry.folder\n    params: {manifest: '" +
                           manifest.string() +
                           "', strict: true}\n"
                           "  - id: bag\n    stage: gantry.record_rosbag\n    inputs: {tile: recording/tile}\n"
                           "    params: {bag: '" +
                           bag.string() + "', " + recorder_params + "}\n";
  RunPipelineText(yaml, bag.parent_path());
}

inline bool SamePixels(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  return a.empty() || cv::norm(a, b, cv::NORM_INF) == 0;
}

// Every Tile field but the ground truth, and every pixel; time within time_tolerance_days.
inline void CheckSameTile(const Tile& a, const Tile& b, double time_tolerance_days = 0) {
  INFO("scan ", a.scan_id, " tile ", a.tile_index);
  CHECK(a.scan_id == b.scan_id);
  CHECK(a.side == b.side);
  if (time_tolerance_days == 0) CHECK(a.time_days == b.time_days);
  else CHECK(std::abs(a.time_days - b.time_days) <= time_tolerance_days);
  CHECK(a.tile_index == b.tile_index);
  CHECK(a.grid_row == b.grid_row);
  CHECK(a.grid_col == b.grid_col);
  CHECK(a.camera_position_mm.x() == b.camera_position_mm.x());
  CHECK(a.camera_position_mm.y() == b.camera_position_mm.y());
  CHECK(a.scale_mm_per_px == b.scale_mm_per_px);
  CHECK(b.image.type() == CV_8UC1);
  CHECK(SamePixels(a.image, b.image));
}

inline void CheckSameStream(const Stream& a, const Stream& b, double time_tolerance_days = 0) {
  REQUIRE(a.order == b.order);
  for (std::size_t i = 0; i < a.tiles.size(); ++i) CheckSameTile(a.tiles[i], b.tiles[i], time_tolerance_days);
  for (std::size_t i = 0; i < a.boundaries.size(); ++i) {
    CHECK(a.boundaries[i].scan_id == b.boundaries[i].scan_id);
    CHECK(a.boundaries[i].side == b.boundaries[i].side);
    CHECK(std::abs(a.boundaries[i].time_days - b.boundaries[i].time_days) <= time_tolerance_days);
    CHECK(a.boundaries[i].tiles_emitted == b.boundaries[i].tiles_emitted);
    CHECK(a.boundaries[i].tiles_skipped == b.boundaries[i].tiles_skipped);
  }
}

// A synthetic burst with a known answer. The comb: light wax (170) with dark open cells (60,
// radius 5 px) every 16 px, shifted per stop so that stops differ. In frame f a bee (a grey disc,
// 100, radius 12 px) sits at (20 + 30 f, 32): 30 px apart, so no pixel is covered in two frames
// and the per-pixel median of 3 frames is the bare comb. Frame 1 hides the cell at (56, 40).
inline constexpr int kBurstWidthPx = 96, kBurstHeightPx = 64;
inline cv::Mat BurstComb(int stop) {
  cv::Mat comb(kBurstHeightPx, kBurstWidthPx, CV_8UC1, cv::Scalar(170));
  for (int y = 8; y < kBurstHeightPx; y += 16)
    for (int x = 8; x < kBurstWidthPx; x += 16) cv::circle(comb, {x, y}, 5, cv::Scalar(60 + 10 * stop), cv::FILLED);
  return comb;
}
inline cv::Point BurstBee(int frame) { return {20 + 30 * frame, 32}; }
inline cv::Mat BurstFrame(int stop, int frame) {
  cv::Mat image = BurstComb(stop);
  cv::circle(image, BurstBee(frame), 12, cv::Scalar(100), cv::FILLED);
  return image;
}

// Writes `stops` stops of `frames` BurstFrame images each as a folder recording (manifest.csv in
// `folder`): stop s at (10 + 25 s, 20) mm, each frame 0.1 mm further (dead-reckoning jitter),
// 1.07 s apart; tile index per stop, or per frame as in the Scanning Bee series. Returns the
// manifest.
inline std::filesystem::path WriteBurstFolder(const std::filesystem::path& folder, int stops, int frames,
                                              bool tile_per_frame) {
  std::filesystem::create_directories(folder);
  std::ofstream manifest(folder / recording::kManifestFileName);
  manifest << recording::ManifestHeaderLine();
  for (int s = 0; s < stops; ++s) {
    for (int f = 0; f < frames; ++f) {
      const std::string name = "stop_" + std::to_string(s) + "_frame_" + std::to_string(f) + ".png";
      REQUIRE(cv::imwrite((folder / name).string(), BurstFrame(s, f)));
      recording::ManifestRow row;
      row.time_days = 1 + (10.0 * s + 1.07 * f) / 86400;
      row.tile_index = tile_per_frame ? s * frames + f : s;
      row.grid_col = s;
      row.x_mm = 10 + 25 * s + 0.1 * f;
      row.y_mm = 20;
      row.scale_mm_per_px = 0.067;
      row.path = name;
      manifest << recording::ManifestRowLine(row, 0);  // the Unix epoch: time_utc is not read back
    }
  }
  return folder / recording::kManifestFileName;
}

// A small tile for sink conformance: noise from the seed.
inline Tile NoiseTile(std::uint64_t seed, int index) {
  Tile t;
  t.scan_id = 0;
  t.tile_index = index;
  t.grid_col = index;
  t.time_days = 1.0 + index * 3.0 / 86400;
  t.camera_position_mm = {10.0 + index * 17.0, 20.0};
  t.image = cv::Mat(48, 64, CV_8UC1);
  cv::RNG rng(seed * 131 + static_cast<std::uint64_t>(index));
  rng.fill(t.image, cv::RNG::UNIFORM, 0, 256);
  return t;
}

}  // namespace combmap::gantry::testing
