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
  return camera.IsValid(error);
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
  lines_ = ReadManifest(manifest_);
  for (const auto& l : lines_) expected_ += l.row.has_value();
  if (options_.camera.undistort) undistorter_.emplace(options_.camera.camera_matrix, options_.camera.distortion_coeffs);
}

void FolderSource::Skip(int line, const std::string& metric, const std::string& reason) {
  const std::string where = fmt::format("{}:{}", manifest_.string(), line);
  if (options_.strict) throw std::runtime_error(fmt::format("{}: {}", where, reason));
  context_.Warn(fmt::format("{}: {}; tile skipped", where, reason));
  context_.metrics->Add(metric, 1);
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

bool FolderSource::Next(SourceOutputs& out) {
  while (next_ < lines_.size()) {
    const ManifestLine& ml = lines_[next_];
    if (!ml.row) {
      ++next_;
      Skip(ml.line, "skipped_malformed_row", "malformed row: " + ml.error);
      continue;
    }
    const ManifestRow& row = *ml.row;
    if (in_scan_ && row.scan_id != scan_.scan_id) {
      EndScan(out);  // this line is read again by the next call
      return true;
    }
    ++next_;
    if (ended_scans_.count(row.scan_id)) {
      Skip(ml.line, "skipped_malformed_row",
           fmt::format("scan {} already ended (its rows must be contiguous)", row.scan_id));
      continue;
    }
    if (!in_scan_) {
      in_scan_ = true;
      scan_.scan_id = row.scan_id;
      scan_.side = row.side;
      scan_.time_days = row.time_days;
    }
    if (row.side != scan_.side) {
      Skip(ml.line, "skipped_malformed_row",
           fmt::format("side {} differs from side {} of scan {}", row.side, scan_.side, row.scan_id));
      continue;
    }
    if (!tiles_of_scan_.insert(row.tile_index).second) {
      Skip(ml.line, "skipped_malformed_row",
           fmt::format("tile {} of scan {} appears a second time", row.tile_index, row.scan_id));
      continue;
    }
    if (const auto problem = TileGeometryProblem(kMinTileSidePx, kMinTileSidePx, row.scale_mm_per_px); !problem.empty()) {
      Skip(ml.line, "skipped_bad_geometry", problem);
      continue;
    }
    const std::filesystem::path image_path = manifest_.parent_path() / row.path;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(image_path, ec)) {
      Skip(ml.line, "skipped_missing_image", fmt::format("image '{}' is missing", row.path));
      continue;
    }
    cv::Mat image;
    try {
      image = ReadGrayImage(image_path);
    } catch (const ImageFileError& e) {
      Skip(ml.line, "skipped_corrupt_image", fmt::format("image '{}' {}", row.path, e.reason()));
      continue;
    }
    if (const auto problem = TileGeometryProblem(image.cols, image.rows, row.scale_mm_per_px); !problem.empty()) {
      Skip(ml.line, "skipped_bad_geometry", fmt::format("image '{}': {}", row.path, problem));
      continue;
    }
    Tile tile = row.ToTile();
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
