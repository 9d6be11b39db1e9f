#include "folder_source.hpp"
#include "combmap/tile_bounds.hpp"

#include "combmap/image_file.hpp"

#include <fmt/format.h>

#include <iostream>
#include <stdexcept>

namespace combmap::gantry {

bool FolderSource::Options::IsValid(std::string* error) const {
  if (manifest.empty()) {
    *error = "manifest = '' must name the recording's manifest CSV";
    return false;
  }
  return camera.IsValid(error) && burst.IsValid(error);
}

StageInfo FolderSource::Info() {
  return {.name = "gantry.folder",
          .summary = "recorded scans from image files and a manifest CSV",
          .yaml_example = "id: gantry\n"
                          "stage: gantry.folder\n"
                          "params: {manifest: recordings/2024-10-09/manifest.csv, undistort: false}",
          .outputs = {kTile}};
}

FolderSource::FolderSource(const Options& options, const StageContext& context)
    : options_(options), context_(context), manifest_(context.Resolve(options.manifest)) {
  lines_ = recording::ReadManifest(manifest_);
  if (options_.burst.grouped()) {
    for (std::size_t k = 0; k < lines_.size();) {
      const std::size_t end = lines_[k].row ? StopEnd(k) : k + 1;
      expected_ += lines_[k].row && !ShortStop(k, end);
      k = end;
    }
  } else {
    for (const auto& l : lines_) expected_ += l.row.has_value();
  }
  if (options_.camera.undistort) undistorter_.emplace(options_.camera.camera_matrix, options_.camera.distortion_coeffs);
}

void FolderSource::Skip(int line, const std::string& metric, const std::string& reason, bool whole_tile) {
  const std::string where = fmt::format("{}:{}", manifest_.string(), line);
  if (options_.strict) throw std::runtime_error(fmt::format("{}: {}", where, reason));
  context_.Warn(fmt::format("{}: {}; {} skipped", where, reason, whole_tile ? "tile" : "burst frame"));
  context_.metrics->Add(metric, 1);
  if (!whole_tile) {
    context_.metrics->Add("burst_frames_skipped", 1);
    return;
  }
  context_.metrics->Add("tiles_skipped", 1);
  // A line that belongs to no scan yet counts towards the scan that follows it.
  ++scan_.tiles_skipped;
}

void FolderSource::EndScan(SourceOutputs& out) {
  out.EndScan(scan_);
  ended_scans_.insert(scan_.scan_id);
  in_scan_ = false;
  scan_ = {};
  tiles_of_scan_.clear();
}

bool FolderSource::ShortStop(std::size_t first, std::size_t end) const {
  return static_cast<int>(end - first) < options_.burst.burst_min_frames;
}

std::size_t FolderSource::StopEnd(std::size_t first) const {
  if (!options_.burst.grouped()) return first + 1;
  const recording::ManifestRow& r0 = *lines_[first].row;
  const Eigen::Vector2d p0(r0.x_mm, r0.y_mm);
  std::size_t end = first + 1;
  // Malformed lines inside a burst are its frames (reported as skipped frames).
  for (std::size_t k = first + 1; k < lines_.size(); ++k) {
    const auto& r = lines_[k].row;
    if (!r) continue;
    if (r->scan_id != r0.scan_id || r->side != r0.side || !options_.burst.SameStop(p0, {r->x_mm, r->y_mm})) break;
    end = k + 1;
  }
  return end;
}

bool FolderSource::AcceptTile(const recording::ManifestLine& ml, std::size_t frames) {
  const recording::ManifestRow& row = *ml.row;
  const std::string others = frames > 1 ? fmt::format(" (with the {} other frames of its stop)", frames - 1) : "";
  if (ended_scans_.count(row.scan_id)) {
    Skip(ml.line, "skipped_malformed_row",
         fmt::format("scan {} already ended (its rows must be contiguous){}", row.scan_id, others));
    return false;
  }
  if (!in_scan_) {
    in_scan_ = true;
    scan_.scan_id = row.scan_id;
    scan_.side = row.side;
    scan_.time_days = row.time_days;
  }
  if (row.side != scan_.side) {
    Skip(ml.line, "skipped_malformed_row",
         fmt::format("side {} differs from side {} of scan {}{}", row.side, scan_.side, row.scan_id, others));
    return false;
  }
  if (!tiles_of_scan_.insert(row.tile_index).second) {
    Skip(ml.line, "skipped_malformed_row",
         fmt::format("tile {} of scan {} appears a second time{}", row.tile_index, row.scan_id, others));
    return false;
  }
  if (const auto problem = TileGeometryProblem(kMinTileSidePx, kMinTileSidePx, row.scale_mm_per_px); !problem.empty()) {
    Skip(ml.line, "skipped_bad_geometry", problem + others);
    return false;
  }
  return true;
}

cv::Mat FolderSource::ReadFrame(const recording::ManifestLine& ml, bool whole_tile) {
  const recording::ManifestRow& row = *ml.row;
  const std::filesystem::path image_path = manifest_.parent_path() / row.path;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(image_path, ec)) {
    Skip(ml.line, "skipped_missing_image", fmt::format("image '{}' is missing", row.path), whole_tile);
    return {};
  }
  cv::Mat image;
  try {
    image = ReadGrayImage(image_path);
  } catch (const ImageFileError& e) {
    Skip(ml.line, "skipped_corrupt_image", fmt::format("image '{}' {}", row.path, e.reason()), whole_tile);
    return {};
  }
  if (const auto problem = TileGeometryProblem(image.cols, image.rows, row.scale_mm_per_px); !problem.empty()) {
    Skip(ml.line, "skipped_bad_geometry", fmt::format("image '{}': {}", row.path, problem), whole_tile);
    return {};
  }
  return image;
}

void FolderSource::SkipShortStop(const recording::ManifestLine& ml, std::size_t frames) {
  context_.Warn(fmt::format("{}:{}: a stop of {} frame{}, fewer than burst_min_frames = {} (taken while moving?); skipped",
                            manifest_.string(), ml.line, frames, frames == 1 ? "" : "s", options_.burst.burst_min_frames));
  context_.metrics->Add("skipped_short_burst", static_cast<double>(frames));
  context_.metrics->Add("burst_frames_skipped", static_cast<double>(frames));
}

StopBurst FolderSource::ReadStopFrames(std::size_t first, std::size_t end) {
  const bool burst = options_.burst.grouped();
  StopBurst frames;
  for (std::size_t k = first; k < end; ++k) {
    const recording::ManifestLine& f = lines_[k];
    if (!f.row) {
      Skip(f.line, "skipped_malformed_row", "malformed row: " + f.error, false);
      continue;
    }
    cv::Mat image = ReadFrame(f, !burst);
    if (!image.empty()) frames.Add(std::move(image), fmt::format("{}:{}: image '{}'", manifest_.string(), f.line, f.row->path));
  }
  return frames;
}

bool FolderSource::Next(SourceOutputs& out) {
  while (next_ < lines_.size()) {
    const recording::ManifestLine& ml = lines_[next_];
    if (!ml.row) {
      ++next_;
      Skip(ml.line, "skipped_malformed_row", "malformed row: " + ml.error);
      continue;
    }
    if (in_scan_ && ml.row->scan_id != scan_.scan_id) {
      EndScan(out);  // this line is read again by the next call
      return true;
    }
    const std::size_t first = next_, end = StopEnd(first);
    next_ = end;
    if (ShortStop(first, end)) {
      SkipShortStop(ml, end - first);
      continue;
    }
    if (!AcceptTile(ml, end - first)) continue;
    StopBurst frames = ReadStopFrames(first, end);
    const bool burst = options_.burst.grouped();
    if (frames.empty()) {
      if (burst) Skip(ml.line, "skipped_empty_burst", fmt::format("none of the stop's {} frames can be used", end - first));
      continue;
    }
    if (burst) context_.metrics->Add("burst_frames", static_cast<double>(frames.size()));
    Tile tile = ml.row->ToTile();
    cv::Mat image = frames.Fuse(options_.burst.fuse.fusion());
    tile.image = undistorter_ ? undistorter_->Apply(image) : std::move(image);
    out.SetKey(tile.key());
    out.Emit(kTile, std::move(tile));
    ++scan_.tiles_emitted;
    context_.metrics->Add("tiles_emitted", 1);
    return true;
  }
  if (in_scan_) {
    EndScan(out);
    return true;
  }
  return false;
}

}  // namespace combmap::gantry
