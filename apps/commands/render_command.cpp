// `combmap render`: the map pictures (spatial, semantic, debug; docs/viewer.md) of a map file or
// of the snapshot of a map history that was current at a given day.

#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <optional>

#include "cli_common.hpp"
#include "combmap/map_io.hpp"
#include "combmap/options_yaml.hpp"
#include "combmap/viewer/map_pictures.hpp"
#include "combmap/viewer/scan_mosaic.hpp"

namespace combmap::cli {

namespace fs = std::filesystem;

namespace {

struct RenderArgs {
  std::string map;
  std::optional<double> at_days;
  std::string out = "pictures";
  std::string view = "all";
  std::string mosaic;
  std::optional<std::int64_t> scan;
  std::string params_file;
  std::vector<std::string> overrides;
};

int Render(const RenderArgs& args) {
  viewer::PictureOptions options;
  Diagnostics d;
  const auto sources = CommandLineParams(args.params_file, args.overrides, "px_per_mm=12", &d);
  for (std::size_t i = 0; i < sources.size(); ++i) {
    LoadOptions(sources[i].params, sources[i].file, "render", &options, &d, i + 1 == sources.size());
  }
  d.ThrowIfAny("invalid picture parameters");

  std::vector<viewer::View> views;
  if (args.view == "all") {
    views = {viewer::View::kSpatial, viewer::View::kSemantic, viewer::View::kDebug};
  } else if (auto v = viewer::ParseView(args.view)) {
    views = {*v};
  } else {
    throw std::invalid_argument(fmt::format("--view {}: use spatial, semantic, debug or all", args.view));
  }

  if (!fs::exists(args.map)) throw std::runtime_error(fmt::format("map '{}': no such file or directory", args.map));
  const fs::path snapshot = FindMapSnapshot(args.map, args.at_days);
  const CombMap map = ReadMapFile(snapshot);
  viewer::ScanMosaic mosaic;
  if (!args.mosaic.empty()) mosaic = viewer::ReadMosaic(args.mosaic);
  // The debug view marks the cells seen by the mosaic's scan, or by the latest scan in the map.
  const std::int64_t scan = args.scan ? *args.scan : !mosaic.empty() ? mosaic.scan_id : viewer::LatestScanSeen(map);

  fs::create_directories(args.out);
  std::cout << fmt::format("{}: side {}, day {:.2f}, {} cells, {} scans merged\n", snapshot.string(), map.side,
                           map.time_days, map.cells.size(), map.scans);
  for (viewer::View v : views) {
    const fs::path file = fs::path(args.out) / fmt::format("{}.png", viewer::ToString(v));
    viewer::WritePng(file, viewer::Render(v, map, &mosaic, scan, options));
    std::cout << "wrote " << file.string() << "\n";
  }
  return kExitOk;
}

}  // namespace

void AddRenderCommand(CLI::App& app, Command* run) {
  auto args = std::make_shared<RenderArgs>();
  auto* cmd = app.add_subcommand("render", "draw the map pictures (spatial, semantic, debug) of a map file or map history");
  cmd->add_option("map", args->map, "a map file (.cmap) or a run's map history directory")->required();
  cmd->add_option("--at", args->at_days, "history: the map as it was at this day (the newest snapshot not after it)");
  cmd->add_option("--out", args->out, "directory for <view>.png (default: pictures)");
  cmd->add_option("--view", args->view, "spatial, semantic, debug or all (default: all)")
      ->check(CLI::IsMember({"spatial", "semantic", "debug", "all"}));
  cmd->add_option("--mosaic", args->mosaic,
                  "debug view: a stitched scan saved by viewer.pictures (mosaic.png, with mosaic.json beside it)");
  cmd->add_option("--scan", args->scan, "debug view: the scan whose sightings are marked (default: the mosaic's or the latest)");
  cmd->add_option("--params", args->params_file, "YAML file with picture parameters (see `combmap inspect viewer.pictures`)");
  AddSetOption(cmd, &args->overrides, "a picture parameter: name=value (repeatable), e.g. px_per_mm=12");
  cmd->callback([run, args] { *run = [args] { return Render(*args); }; });
}

}  // namespace combmap::cli
