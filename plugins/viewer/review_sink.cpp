#include "review_sink.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "combmap/review/observation_log.hpp"
#include "combmap/review/scan_pyramid.hpp"

namespace combmap::viewer {

namespace {

// Cells bucketed on a square grid a little wider than the largest search radius, so a detection
// looks at its own bucket and the eight around it.
class CellGrid {
 public:
  CellGrid(const CombMap& map, double radius_factor) : map_(map), factor_(radius_factor) {
    for (const Cell& c : map.cells) bucket_mm_ = std::max(bucket_mm_, c.radius_mm * factor_);
    for (std::size_t i = 0; i < map.cells.size(); ++i) buckets_[Key(map.cells[i].position_mm)].push_back(i);
  }
  // The nearest cell whose centre is within factor x its radius of p; nullptr if none.
  const Cell* Nearest(const Eigen::Vector2d& p) const {
    const Cell* best = nullptr;
    double best_d = std::numeric_limits<double>::infinity();
    const auto [bx, by] = Bucket(p);
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        const auto it = buckets_.find(Pack(bx + dx, by + dy));
        if (it == buckets_.end()) continue;
        for (std::size_t i : it->second) {
          const Cell& c = map_.cells[i];
          const double d = (c.position_mm - p).norm();
          if (d <= c.radius_mm * factor_ && d < best_d) best = &c, best_d = d;
        }
      }
    }
    return best;
  }

 private:
  std::pair<std::int64_t, std::int64_t> Bucket(const Eigen::Vector2d& p) const {
    return {static_cast<std::int64_t>(std::floor(p.x() / bucket_mm_)), static_cast<std::int64_t>(std::floor(p.y() / bucket_mm_))};
  }
  static std::int64_t Pack(std::int64_t x, std::int64_t y) { return x * 1'000'003 + y; }
  std::int64_t Key(const Eigen::Vector2d& p) const {
    const auto [x, y] = Bucket(p);
    return Pack(x, y);
  }
  const CombMap& map_;
  double factor_;
  double bucket_mm_ = 1;
  std::unordered_map<std::int64_t, std::vector<std::size_t>> buckets_;
};

}  // namespace

bool ReviewSink::Options::IsValid(std::string* error) const {
  *error = CheckOutputName("dir", dir);
  return error->empty();
}

StageInfo ReviewSink::Info() {
  return {.name = "viewer.review",
          .summary = "saves each mapped scan as a JPEG tile pyramid and its detections by cell, for `combmap review`",
          .yaml_example = "id: review\n"
                          "stage: viewer.review\n"
                          "inputs: {map: map/map, tile: gantry/tile, positions: map/positions,\n"
                          "         detections: detect/detections, classes: classify/classes}\n"
                          "params: {px_per_mm: 12, jpeg_quality: 85}",
          .inputs = {kMap, kTile, kPositions, kDetections, kClasses},
          // Detections wait for their scan's map, which follows the scan's tiles: keys in order.
          .scan_ordered = true};
}

ReviewSink::ReviewSink(const Options& options, const StageContext& context)
    : options_(options), context_(context), tiles_(options.px_per_mm) {
  std::filesystem::create_directories(context.output_dir / options.dir);
}

void ReviewSink::Process(const Inputs& in, Outputs&) {
  if (auto detections = in.Share(kDetections)) detections_[in.key()] = {detections, in.Share(kClasses)};
  for (const Tile* tile : in.All(kTile)) {
    if (tiles_.scan_id() && *tiles_.scan_id() != tile->scan_id) tiles_.Clear(), placed_.clear();
    tiles_.Add(*tile);
    placed_.push_back({tile->key(), tile->camera_position_mm, tile->scale_mm_per_px,
                       Eigen::Vector2d(tile->image.cols, tile->image.rows)});
  }
  if (const TilePositions* positions = in.Get(kPositions)) Place(*positions);
  if (auto map = in.Share(kMap)) SaveScan(*map, in.key().scan);
}

// The scan's tiles at the map's registered positions, in its order; tiles it did not merge go.
void ReviewSink::Place(const TilePositions& positions) {
  tiles_.Place(positions);
  std::vector<PlacedTile> placed;
  for (const TilePosition& t : positions.tiles) {
    auto it = std::find_if(placed_.begin(), placed_.end(), [&](const PlacedTile& p) { return p.key == t.key; });
    if (it == placed_.end()) continue;
    it->camera_position_mm = t.camera_position_mm;
    placed.push_back(*it);
  }
  placed_ = std::move(placed);
}

void ReviewSink::SaveScan(const CombMap& map, std::int64_t scan_id) {
  const std::filesystem::path dir = context_.output_dir / options_.dir / fmt::format("scan_{:06d}", scan_id);
  if (tiles_.scan_id() == scan_id && tiles_.tiles() > 0) {
    const ScanMosaic mosaic = tiles_.Build(options_.max_image_px);
    review::PyramidInfo info;
    info.scan_id = scan_id;
    info.time_days = map.time_days;
    info.origin_mm = mosaic.origin_mm;
    info.px_per_mm = mosaic.px_per_mm;
    info.tile_px = options_.tile_px;
    review::WriteScanPyramid(dir, mosaic.image, info, options_.jpeg_quality);
    context_.metrics->Add("pyramids", 1);
  }
  const auto records = MatchDetections(map, scan_id);
  review::WriteObservations(dir / "observations.bin", records);
  context_.metrics->Add("observations", static_cast<double>(records.size()));
  std::erase_if(detections_, [&](const auto& e) { return e.first.scan <= scan_id; });
}

std::vector<review::ObservationRecord> ReviewSink::MatchDetections(const CombMap& map, std::int64_t scan_id) {
  const CellGrid grid(map, options_.match_radius_factor);
  std::vector<review::ObservationRecord> records;
  std::int64_t unclaimed = 0;
  for (const PlacedTile& t : placed_) {
    const auto it = detections_.find(t.key);
    if (t.key.scan != scan_id || it == detections_.end()) continue;
    const Detections& d = *it->second.detections;
    const CellClasses* classes = it->second.classes.get();
    const double scale = d.scale_mm_per_px > 0 ? d.scale_mm_per_px : t.scale_mm_per_px;
    for (std::size_t i = 0; i < d.cells.size(); ++i) {
      // Tile::PixelToHive_mm with the registered position.
      const Eigen::Vector2d p = t.camera_position_mm + (d.cells[i].centre_px - t.size_px / 2) * scale;
      const Cell* cell = grid.Nearest(p);
      if (!cell) {
        ++unclaimed;
        continue;
      }
      review::ObservationRecord r;
      r.cell_id = static_cast<std::int32_t>(cell->id);
      r.tile_index = static_cast<std::uint16_t>(t.key.tile);
      r.x_mm = static_cast<float>(p.x());
      r.y_mm = static_cast<float>(p.y());
      r.radius_mm = static_cast<float>(d.cells[i].radius_px * scale);
      r.score = d.cells[i].score;
      if (classes && i < classes->probabilities.size()) r.class_probabilities = classes->probabilities[i];
      records.push_back(r);
    }
  }
  context_.metrics->Add("detections_unclaimed", static_cast<double>(unclaimed));
  return records;
}

}  // namespace combmap::viewer
