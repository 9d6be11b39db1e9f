#include "pictures_sink.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <stdexcept>

#include "combmap/map_io.hpp"

namespace combmap::viewer {

bool MapPictures::Options::IsValid(std::string* error) const {
  *error = CheckOutputName("dir", dir);
  if (!error->empty()) return false;
  if (views.empty()) {
    *error = "views = [] must name at least one of spatial, semantic, debug";
    return false;
  }
  for (std::size_t i = 0; i < views.size(); ++i) {
    if (std::find(views.begin(), views.begin() + static_cast<std::ptrdiff_t>(i), views[i]) != views.begin() + static_cast<std::ptrdiff_t>(i)) {
      *error = fmt::format("views names '{}' twice", views[i]);
      return false;
    }
  }
  return true;
}

StageInfo MapPictures::Info() {
  return {.name = "viewer.pictures",
          .summary = "draws the spatial and semantic maps and the stitched debug view as PNG pictures",
          .yaml_example = "id: pictures\n"
                          "stage: viewer.pictures\n"
                          "inputs: {map: map/map, tile: gantry/tile, positions: map/positions}\n"
                          "params: {views: [spatial, semantic, debug], write: each_scan, px_per_mm: 10}",
          .inputs = {kMap, kTile, kPositions},
          // Tiles are kept per scan and the map follows its scan's tiles: keys must come in order.
          .scan_ordered = true};
}

MapPictures::MapPictures(const Options& options, const StageContext& context)
    : options_(options), context_(context), tiles_(options.picture.px_per_mm), journal_(context) {
  for (const auto& v : options.views) views_.push_back(*ParseView(v));
  debug_ = std::find(views_.begin(), views_.end(), View::kDebug) != views_.end();
  std::filesystem::create_directories(context.output_dir / options.dir);
}

void MapPictures::Process(const Inputs& in, Outputs&) {
  // Tiles come one per key (or several on one key); the map's registered positions come with its map.
  for (const Tile* tile : debug_ ? in.All(kTile) : std::vector<const Tile*>{}) {
    if (tiles_.scan_id() && *tiles_.scan_id() != tile->scan_id) tiles_.Clear();
    tiles_.Add(*tile);
  }
  if (const TilePositions* positions = in.Get(kPositions); positions && debug_) tiles_.Place(*positions);
  auto map = in.Share(kMap);
  if (!map) return;
  latest_ = map;
  latest_scan_ = in.key().scan;
  if (debug_) {
    mosaic_ = tiles_.scan_id() == latest_scan_ ? tiles_.Build(options_.picture.max_image_px) : ScanMosaic{};
    if (options_.save_mosaic && !mosaic_.empty()) WriteMosaic(context_.output_dir / options_.dir / "mosaic.png", mosaic_);
  }
  if (options_.write == "each_scan") Draw(*map, latest_scan_, fmt::format("_scan_{:06d}", latest_scan_));
  if (Resumable()) SaveLatest();
}

void MapPictures::SaveLatest() const {
  journal_.Write(latest_scan_, "map.cmap", MapFileBytes(*latest_));
  if (!mosaic_.empty()) WriteMosaic(journal_.PathOf(latest_scan_, "mosaic.png"), mosaic_);
  journal_.MarkDone(latest_scan_);
  journal_.RemoveAllBut(latest_scan_);
}

std::optional<std::int64_t> MapPictures::CheckpointedScan() const {
  const auto scans = journal_.SavedScans();
  if (scans.empty()) return std::nullopt;
  return scans.back();
}

// The latest saved map (and its scan's mosaic): if the resume point is before it, the scans
// replayed after it replace it, as they would have in the uninterrupted run.
void MapPictures::RestoreCheckpoint(std::int64_t scan_id) {
  (void)scan_id;
  const auto scans = journal_.SavedScans();
  if (scans.empty()) return;
  latest_scan_ = scans.back();
  const std::string label = (journal_.dir() / fmt::format("scan_{:06d}.map.cmap", latest_scan_)).string();
  const auto bytes = journal_.Read(latest_scan_, "map.cmap");
  if (!bytes) throw std::runtime_error(fmt::format("'{}' is missing", label));
  latest_ = std::make_shared<const CombMap>(ParseMapFile(*bytes, label));
  const auto mosaic = journal_.PathOf(latest_scan_, "mosaic.png");
  mosaic_ = debug_ && std::filesystem::exists(mosaic) ? ReadMosaic(mosaic) : ScanMosaic{};
}

void MapPictures::EndOfStream(Outputs&) {
  if (!latest_) {
    context_.Warn("no map arrived (is its 'map' input connected?); nothing drawn");
    return;
  }
  if (options_.write == "end") Draw(*latest_, latest_scan_, "");
}

void MapPictures::Draw(const CombMap& map, std::int64_t scan_id, const std::string& suffix) {
  const auto start = std::chrono::steady_clock::now();
  for (View v : views_) {
    const auto file = context_.output_dir / options_.dir / fmt::format("{}{}.png", ToString(v), suffix);
    WritePng(file, Render(v, map, &mosaic_, scan_id, options_.picture));
    ++pictures_;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  context_.metrics->Set("pictures", static_cast<double>(pictures_), "count", "pictures written");
  context_.metrics->Set("seconds_per_map", seconds, "s", "time to draw and write the latest map's pictures");
  context_.metrics->Set("cells", static_cast<double>(map.cells.size()), "count", "cells in the latest map drawn");
}

}  // namespace combmap::viewer
