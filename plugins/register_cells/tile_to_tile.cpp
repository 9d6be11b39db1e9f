#include "tile_to_tile.hpp"

#include <fmt/format.h>

#include <cstdlib>
#include <stdexcept>

namespace combmap::register_cells {

bool TileToTileOptions::IsValid(std::string* error) const {
  if (!within_scan && !between_scans) {
    if (error) *error = "within_scan = false and between_scans = false: nothing would be registered";
    return false;
  }
  return registration.IsValid(error);
}

StageInfo TileToTile::Info() {
  return {.name = "register_cells.tile_to_tile",
          .summary = "Algorithm 1 between neighbouring tiles of a scan and the same tile of consecutive scans",
          .yaml_example =
              "id: register\n"
              "stage: register_cells.tile_to_tile\n"
              "inputs: {tile: gantry/tile, detections: detect/detections, descriptors: describe/descriptors}\n"
              "params: {criterion: visual, g_threshold_mm: 3.5, l_threshold_mm: 1.3}",
          .inputs = {kTile, kDetections, kDescriptors},
          .outputs = {kPairs},
          .scan_ordered = true};
}

TileToTile::TileToTile(const Options& options, const StageContext& context)
    : options_(options), metrics_(context.metrics) {}

void TileToTile::Register(const SeenTile& moving, const SeenTile& fixed, Outputs& out) {
  // The fixed tile is small (a few hundred cells): building its index per pair costs little.
  const registration::CellIndex index(fixed.points);
  Correspondences c = registration::RegisterCells(index, moving.points, options_.registration);
  c.moving = moving.key;
  c.fixed = fixed.key;
  if (metrics_) {
    metrics_->Add(c.rejected ? "pairs_rejected" : "pairs_registered", 1);
    if (!c.rejected) metrics_->Add("correspondences", static_cast<double>(c.pairs.size()));
  }
  out.Emit(kPairs, std::move(c));
}

void TileToTile::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  const Detections& detections = *in.Get(kDetections);
  const CellDescriptors* descriptors = in.Get(kDescriptors);
  const bool visual = options_.registration.criterion != RegistrationCriterion::kSpatial;
  if (visual && (descriptors == nullptr || descriptors->descriptors.size() != detections.cells.size())) {
    throw std::invalid_argument(fmt::format(
        "criterion {} needs one descriptor per detection: tile {} has {} detections and {} descriptors "
        "(connect the 'descriptors' input, e.g. describe_cells.xresnet, or use criterion: spatial)",
        registration::CriterionName(options_.registration.criterion), tile.tile_index, detections.cells.size(),
        descriptors ? descriptors->descriptors.size() : 0));
  }
  SeenTile seen;
  seen.key = tile.key();
  seen.side = tile.side;
  seen.row = tile.grid_row;
  seen.col = tile.grid_col;
  if (descriptors && descriptors->descriptors.size() == detections.cells.size()) seen.descriptors = descriptors->descriptors;
  seen.points.reserve(detections.cells.size());
  for (std::size_t i = 0; i < detections.cells.size(); ++i) {
    registration::CellPoint p;
    p.position_mm = tile.PixelToHive_mm(detections.cells[i].centre_px);
    p.id = static_cast<std::int64_t>(i);  // fixed_id: the index into the fixed tile's detections
    if (!seen.descriptors.empty()) p.descriptor = &seen.descriptors[i];
    seen.points.push_back(p);
  }

  if (options_.within_scan) {
    for (const SeenTile& other : current_[tile.side]) {
      if (std::abs(other.row - seen.row) + std::abs(other.col - seen.col) == 1) Register(seen, other, out);
    }
  }
  if (options_.between_scans) {
    const auto side = previous_.find(tile.side);
    if (side != previous_.end()) {
      const auto same = side->second.find(tile.tile_index);
      if (same != side->second.end()) Register(seen, same->second, out);
    }
  }
  current_[tile.side].push_back(std::move(seen));
}

void TileToTile::EndOfScan(const ScanBoundary&, Outputs&) {
  // A scan covers one side: its tiles become that side's previous scan.
  for (auto& [side, tiles] : current_) {
    if (tiles.empty()) continue;
    auto& prev = previous_[side];
    prev.clear();
    for (SeenTile& t : tiles) {
      const int index = t.key.tile;
      prev.emplace(index, std::move(t));
    }
    tiles.clear();
  }
}

}  // namespace combmap::register_cells
