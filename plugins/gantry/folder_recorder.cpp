#include "folder_recorder.hpp"

#include <fmt/format.h>

#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "combmap/recording/manifest.hpp"

namespace combmap::gantry {

namespace fs = std::filesystem;

bool FolderRecorder::Options::IsValid(std::string* error) const {
  *error = CheckOutputName("folder", folder);
  return error->empty();
}

StageInfo FolderRecorder::Info() {
  return {.name = "gantry.record_folder",
          .summary = "records tiles as image files plus a manifest CSV (read back by gantry.folder)",
          .yaml_example = "id: record\n"
                          "stage: gantry.record_folder\n"
                          "inputs: {tile: gantry/tile}\n"
                          "params: {folder: recording, image_format: png}",
          .inputs = {kTile},
          // The manifest lists tiles in the order they arrive; gantry.folder needs scans contiguous.
          .scan_ordered = true};
}

FolderRecorder::FolderRecorder(const Options& options, const StageContext& context)
    : options_(options), context_(context), folder_(context.output_dir / options.folder) {}

// With the first tile (or at the end), not in the constructor: a resume that is refused must find
// the recording as it was (docs/runtime.md, "Resume").
void FolderRecorder::OpenManifest() {
  if (manifest_.is_open()) return;
  fs::create_directories(folder_);
  const fs::path file = folder_ / recording::kManifestFileName;
  manifest_.open(file, std::ios::trunc);
  if (!manifest_) throw std::runtime_error("cannot write " + file.string());
  manifest_ << recording::ManifestHeaderLine() << std::flush;
}

void FolderRecorder::Process(const Inputs& in, Outputs&) {
  const Tile& tile = *in.Get(kTile);
  OpenManifest();
  const std::string dir = fmt::format("scan_{:06d}", tile.scan_id);
  const std::string name = fmt::format("tile_{:04d}.{}", tile.tile_index, options_.image_format);
  fs::create_directories(folder_ / dir);
  // Written under a temporary name and renamed, so a crash never leaves a partial image under
  // the name a manifest row points to.
  const fs::path final_path = folder_ / dir / name;
  const fs::path temp_path = folder_ / dir / ("." + name + ".part." + options_.image_format);
  std::vector<int> flags;
  if (options_.image_format == "jpg") flags = {cv::IMWRITE_JPEG_QUALITY, options_.jpeg_quality};
  if (!cv::imwrite(temp_path.string(), tile.image, flags)) {
    throw std::runtime_error(fmt::format("cannot write {} (image {}x{} type {})", temp_path.string(), tile.image.cols,
                                         tile.image.rows, tile.image.type()));
  }
  fs::rename(temp_path, final_path);
  manifest_ << recording::ManifestRowLine(recording::ManifestRow::Of(tile, dir + "/" + name), context_.season_epoch_unix_s) << std::flush;
  if (!manifest_) throw std::runtime_error("cannot append to " + (folder_ / recording::kManifestFileName).string());
  context_.metrics->Add("tiles_written", 1);
}

void FolderRecorder::Close() {
  OpenManifest();  // a run without tiles still leaves its (empty) manifest
  manifest_.close();
}

}  // namespace combmap::gantry
