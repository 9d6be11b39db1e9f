#include "map_update.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "combmap/map_io.hpp"
#include "combmap/season_time.hpp"
#include "reference_tiles_io.hpp"
#include "review_corrections.hpp"

namespace combmap::map {
namespace {

namespace fs = std::filesystem;

fs::path SnapshotPath(const fs::path& dir, std::int64_t scan_id) { return dir / fmt::format("scan_{:06d}.cmap", scan_id); }
// Each scan's reference images, kept for the last kKeptReferenceScans scans of the side: a resume
// goes back to the earliest scan every resumable stage saved, which may be one or two before the
// map's last.
fs::path ReferencesPath(const fs::path& dir, std::int64_t scan_id) {
  return dir / fmt::format("scan_{:06d}.references.bin", scan_id);
}
constexpr std::size_t kKeptReferenceScans = 3;
fs::path DiagnosticsPath(const fs::path& dir, std::int64_t scan_id) {
  return dir / fmt::format("scan_{:06d}.diagnostics.json", scan_id);
}
// How far the review corrections were applied when that scan's map was written (resume reads it).
fs::path CorrectionsAppliedPath(const fs::path& dir, std::int64_t scan_id) {
  return dir / fmt::format("scan_{:06d}.review.json", scan_id);
}

#define COMBMAP_DIAGNOSTIC_FIELDS(X)                                                                  \
  X(tiles_registered) X(tiles_rejected) X(tiles_without_detections) X(detections_registered)          \
  X(detections_rejected) X(detections_matched) X(cells_created) X(cells_excluded) X(cells_unconfirmed) \
  X(initial_pairs)                                                                                    \
  X(initial_pairs_rejected) X(initial_tile_maps_rejected)

}  // namespace

std::string DiagnosticsJson(const MapDiagnostics& d, const CombMap& map, double epoch_unix_s, const ScanOffset* offset) {
  nlohmann::json j;
#define X(f) j[#f] = d.f;
  COMBMAP_DIAGNOSTIC_FIELDS(X)
#undef X
  if (offset && offset->estimated) {
    j["scan_offset_mm"] = {offset->shift_mm.x(), offset->shift_mm.y()};
    j["scan_offset_distinctness"] = offset->distinctness;
    j["scan_offset_votes"] = offset->votes;
    j["scan_offset_from"] = offset->from_images ? "images" : "detections";
  }
  j["cells_in_map"] = map.cells.size();
  j["scans_merged"] = map.scans;
  j["last_scan_id"] = map.last_scan_id;
  j["time_days"] = map.time_days;
  j["time_utc"] = SeasonTimeUtc(map.time_days, epoch_unix_s);
  return j.dump(2) + "\n";
}

MapDiagnostics DiagnosticsFromJson(const std::string& text) {
  const auto j = nlohmann::json::parse(text);
  MapDiagnostics d;
#define X(f) d.f = j.at(#f).get<std::int64_t>();
  COMBMAP_DIAGNOSTIC_FIELDS(X)
#undef X
  return d;
}

std::string DiagnosticsMarkdown(const MapDiagnostics& d, const CombMap& map) {
  std::string s = "| | count |\n|---|---|\n";
  auto row = [&](const char* name, std::int64_t v) { s += fmt::format("| {} | {} |\n", name, v); };
  row("tiles registered", d.tiles_registered);
  row("tiles rejected", d.tiles_rejected);
  row("tiles rejected, no detections", d.tiles_without_detections);
  row("detections registered", d.detections_registered);
  row("detections rejected", d.detections_rejected);
  row("detections matched to a cell", d.detections_matched);
  row("cells created", d.cells_created);
  row("cells excluded (NMS)", d.cells_excluded);
  row("cells removed, detected in too few views", d.cells_unconfirmed);
  row("cells in the final map", static_cast<std::int64_t>(map.cells.size()));
  row("initial map: image pairs", d.initial_pairs);
  row("initial map: image pairs rejected", d.initial_pairs_rejected);
  row("initial map: tile maps rejected", d.initial_tile_maps_rejected);
  return s;
}

StageInfo MapUpdate::Info() {
  return {.name = "map.update",
          .summary = "builds the comb map from the first scans and updates it with every later tile",
          .yaml_example = R"(- id: map
  stage: map.update
  inputs: {tile: gantry/tile, detections: detect/detections,
           descriptors: describe/descriptors, classes: classify/classes}
  params: {initial_scans: 5, update_criterion: weighted_visual,
           confusion_matrix_path: cell_classifier_confusion.csv,
           confirm_views: 10, min_detection_rate: 0.3, lattice_min_detection_rate: 0.7, recheck_confirmed: true})",
          .inputs = {kTile, kDetections, kDescriptors, kClasses},
          .outputs = {kMap, kForecast, kPositions, kRegistration},
          .scan_ordered = true};
}

MapUpdate::MapUpdate(const Options& options, const StageContext& context) : options_(options), context_(context) {
  options_.filter = filter::WithResolvedFiles(options_.filter, context);
  builder_ = std::make_unique<MapBuilder>(options_, 0);
}

void MapUpdate::Process(const Inputs& in, Outputs& out) {
  (void)out;  // tiles go out at the end of their scan
  const auto tile = in.Share(kTile);
  const Detections* detections = in.Get(kDetections);
  const CellDescriptors* descriptors = in.Get(kDescriptors);
  const CellClasses* classes = in.Get(kClasses);
  if (side_ < 0) {
    side_ = tile->side;  // the first tile names the side (a restored map has set it already)
    builder_ = std::make_unique<MapBuilder>(options_, side_);
  } else if (tile->side != side_) {
    throw std::invalid_argument(fmt::format(
        "map.update keeps the map of one side; {} is of side {} after tiles of side {} (give the source one side)",
        in.key().ToString(), tile->side, side_));
  }
  TileCells cells;
  cells.key = in.key();
  cells.time_days = tile->time_days;
  cells.odometry_position_mm = tile->camera_position_mm;
  cells.footprint_mm = Eigen::Vector2d(tile->image.cols, tile->image.rows) * tile->scale_mm_per_px;
  if (descriptors && descriptors->descriptors.size() != detections->cells.size())
    throw std::invalid_argument(fmt::format("{}: {} descriptors for {} detections", in.key().ToString(),
                                            descriptors->descriptors.size(), detections->cells.size()));
  if (classes && classes->probabilities.size() != detections->cells.size())
    throw std::invalid_argument(fmt::format("{}: {} class vectors for {} detections", in.key().ToString(),
                                            classes->probabilities.size(), detections->cells.size()));
  std::int64_t ignored = 0;
  for (std::size_t i = 0; i < detections->cells.size(); ++i) {
    const Detection& d = detections->cells[i];
    const double r_mm = d.radius_px * tile->scale_mm_per_px;
    if (r_mm < options_.min_radius_mm || r_mm > options_.max_radius_mm) {
      ++ignored;
      continue;
    }
    cells.centres_mm.push_back(tile->PixelToHive_mm(d.centre_px));
    cells.radii_mm.push_back(r_mm);
    if (descriptors) cells.descriptors.push_back(descriptors->descriptors[i]);
    if (classes) cells.probabilities.push_back(classes->probabilities[i]);
    cells.by_detector.push_back(d.source == DetectionSource::kDetector);
  }
  if (ignored) context_.metrics->Add("detections_ignored", static_cast<double>(ignored), "count");
  if (options_.scan_offset_search_mm > 0 && !tile->image.empty()) {
    const double f = tile->scale_mm_per_px / options_.scan_offset_image_mm_per_px;
    cv::resize(tile->image, cells.thumbnail, cv::Size(), f, f, f < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
  builder_->AddTile(cells);
  if (!scan_tiles_.empty() && scan_tiles_.front().key.scan != tile->scan_id) scan_tiles_.clear();
  scan_tiles_.push_back({tile->key(), tile->grid_row, tile->grid_col, tile->camera_position_mm, tile->camera_position_mm, false});
}

void MapUpdate::EndOfScan(const ScanBoundary& scan, Outputs& out) {
  if (side_ >= 0 && scan.side != side_) return;  // another side's scan passed through
  const bool was_initialised = builder_->initialised();
  const auto outcomes = builder_->EndScan(scan.scan_id, scan.time_days);
  if (!builder_->initialised()) return;
  EmitPositions(scan, outcomes, was_initialised, out);
  if (!options_.review_corrections.empty()) TakeReviewCorrections(scan.scan_id, scan.time_days);
  const CombMap& map = builder_->map();
  const ScanOffset* offset = was_initialised ? &builder_->last_scan_offset() : nullptr;
  const fs::path dir = context_.output_dir / options_.history_dir;
  WriteMapFile(SnapshotPath(dir, scan.scan_id), map);
  WriteFileAtomically(DiagnosticsPath(dir, scan.scan_id), DiagnosticsJson(builder_->diagnostics(), map, context_.season_epoch_unix_s, offset));
  WriteReferenceTiles(ReferencesPath(dir, scan.scan_id), scan.scan_id, builder_->references());
  reference_scans_.push_back(scan.scan_id);
  while (reference_scans_.size() > kKeptReferenceScans) {
    fs::remove(ReferencesPath(dir, reference_scans_.front()));
    reference_scans_.pop_front();
  }
  WriteMapFile(dir / "latest.cmap", map);
  out.Share(kMap, std::make_shared<const CombMap>(map));
  if (options_.forecast_days > 0) out.Share(kForecast, std::make_shared<const CombMap>(builder_->Forecast(options_.forecast_days)));
  const MapDiagnostics& d = builder_->diagnostics();
  auto* m = context_.metrics;
  m->Set("cells", static_cast<double>(map.cells.size()), "count", "cells in the map");
  m->Set("tiles_registered", static_cast<double>(d.tiles_registered), "count", "tiles registered to the map");
  m->Set("tiles_rejected", static_cast<double>(d.tiles_rejected), "count", "tiles whose registration was rejected");
  m->Set("tiles_without_detections", static_cast<double>(d.tiles_without_detections), "count", "tiles with no detections");
  m->Set("cells_excluded", static_cast<double>(d.cells_excluded), "count", "cells removed by NMS");
  if (offset && offset->estimated)
    m->Set("scan_offset_distinctness", offset->distinctness, "ratio",
           "last scan: votes for its odometry offset over the best alias (large: unambiguous)");
}

// The scan's registered camera positions (when M_0 is built: those of its last scan), in the
// order the map merged its tiles.
void MapUpdate::EmitPositions(const ScanBoundary& scan, const std::vector<TileOutcome>& outcomes, bool was_initialised,
                              Outputs& out) {
  TilePositions positions;
  positions.scan_id = scan.scan_id;
  positions.side = side_;
  for (const TileOutcome& o : outcomes) {
    auto tile = std::find_if(scan_tiles_.begin(), scan_tiles_.end(), [&](const TilePosition& t) { return t.key == o.key; });
    if (tile == scan_tiles_.end()) continue;
    tile->camera_position_mm = o.position_mm;
    tile->registered = o.registered;
    positions.tiles.push_back(*tile);
    if (was_initialised && (o.registered || o.rejected)) out.Emit(kRegistration, o.registration);
  }
  scan_tiles_.clear();
  out.Emit(kPositions, std::move(positions));
}

void MapUpdate::TakeReviewCorrections(std::int64_t scan_id, double time_days) {
  fs::path file = options_.review_corrections;
  if (file.is_relative()) file = context_.output_dir / file;
  // Read afresh every scan: corrections made while the run goes on are taken at the next scan.
  const auto corrections = review::ReadCorrections(file);
  const CorrectionsApplied applied =
      ApplyCorrections(builder_->mutable_map(), corrections, corrections_applied_seq_, scan_id, time_days, builder_->filter());
  corrections_applied_seq_ = applied.through_seq;
  WriteFileAtomically(CorrectionsAppliedPath(context_.output_dir / options_.history_dir, scan_id),
                      nlohmann::json{{"corrections_file", file.string()}, {"applied_through_seq", applied.through_seq}}.dump() + "\n");
  auto* m = context_.metrics;
  m->Add("review_relabelled", applied.relabelled);
  m->Add("review_removed", applied.removed);
  m->Add("review_added", applied.added);
  if (applied.unknown_cells) {
    m->Add("review_unknown_cells", applied.unknown_cells);
    context_.Warn(fmt::format("{} corrections in '{}' name cells this map does not hold (another run's map?); skipped", applied.unknown_cells, file.string()));
  }
}

void MapUpdate::EndOfStream(Outputs& out) {
  (void)out;
  WriteDiagnostics();
}

void MapUpdate::WriteDiagnostics() const {
  const fs::path dir = context_.output_dir;
  std::ofstream json(dir / "map_diagnostics.json");
  json << DiagnosticsJson(builder_->diagnostics(), builder_->map(), context_.season_epoch_unix_s);
  std::ofstream md(dir / "map_diagnostics.md");
  md << "# Map diagnostics (the thesis's Tab. 11)\n\n" << DiagnosticsMarkdown(builder_->diagnostics(), builder_->map());
}

std::optional<std::int64_t> MapUpdate::CheckpointedScan() const {
  const fs::path latest = context_.output_dir / options_.history_dir / "latest.cmap";
  if (!fs::is_regular_file(latest)) return std::nullopt;
  return ReadMapFile(latest).last_scan_id;
}

void MapUpdate::RestoreCheckpoint(std::int64_t scan_id) {
  const fs::path dir = context_.output_dir / options_.history_dir;
  const fs::path snapshot = SnapshotPath(dir, scan_id);
  if (!fs::is_regular_file(snapshot))
    throw std::runtime_error(fmt::format("cannot resume after scan {}: '{}' is missing", scan_id, snapshot.string()));
  CombMap map = ReadMapFile(snapshot);
  std::ifstream in(DiagnosticsPath(dir, scan_id));
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (text.empty())
    throw std::runtime_error(fmt::format("cannot resume after scan {}: '{}' is missing", scan_id,
                                         DiagnosticsPath(dir, scan_id).string()));
  side_ = map.side;
  builder_ = std::make_unique<MapBuilder>(options_, side_);
  // The reference images saved with that scan; without them (a run of an older version) the next
  // scan's offset comes from detection votes.
  auto saved = ReadReferenceTiles(ReferencesPath(dir, scan_id));
  ReferenceTiles references;
  if (saved && saved->scan_id == scan_id) references = std::move(saved->references);
  else context_.metrics->Set("resumed_without_reference_images", 1, "count", "the next scan's offset came from detection votes");
  builder_->Restore(std::move(map), DiagnosticsFromJson(text), std::move(references));
  corrections_applied_seq_ = 0;
  if (std::ifstream applied(CorrectionsAppliedPath(dir, scan_id)); applied)
    corrections_applied_seq_ = nlohmann::json::parse(applied).value("applied_through_seq", std::int64_t{0});
  // Snapshots of scans after the resume point belong to the interrupted run; the reference images
  // up to it stay, oldest first, to be trimmed as new scans add theirs.
  reference_scans_.clear();
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    std::int64_t id = 0;
    if (std::sscanf(name.c_str(), "scan_%ld.", &id) != 1) continue;
    if (id > scan_id) fs::remove(e.path());
    else if (name == ReferencesPath({}, id).filename().string()) reference_scans_.push_back(id);
  }
  std::sort(reference_scans_.begin(), reference_scans_.end());
  WriteMapFile(dir / "latest.cmap", builder_->map());
}

}  // namespace combmap::map
