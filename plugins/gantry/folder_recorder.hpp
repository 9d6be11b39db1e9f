#pragma once
// gantry.record_folder — a sink: records every tile it receives as an image file plus a row of
// the manifest CSV that gantry.folder reads back (docs/recordings.md). Each image is complete
// on disk before its row is appended, and the manifest is flushed per tile, so a crash loses
// nothing already written. PNG is lossless: a recording read back gives the same pixels.
//
//   - id: record
//     stage: gantry.record_folder
//     inputs: {tile: gantry/tile}
//     params: {folder: recording, image_format: png}

#include <fstream>

#include "combmap/stage.hpp"

namespace combmap::gantry {

class FolderRecorder final : public Stage {
 public:
  struct Options {
    std::string folder = "recording";
    std::string image_format = "png";
    int jpeg_quality = 95;
    template <class V> void VisitParams(V&& v) {
      v("folder", folder, Param().Doc("recording folder, relative to the run's output directory"));
      v("image_format", image_format, Param().OneOf({"png", "jpg"}).Doc("png is lossless; jpg is smaller"));
      v("jpeg_quality", jpeg_quality, Param().Min(1).Max(100).Doc("JPEG quality when image_format is jpg"));
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Input<Tile> kTile{"tile", "a tile to record"};
  static StageInfo Info();

  FolderRecorder(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;
  void Close() override;

 private:
  Options options_;
  StageContext context_;
  std::filesystem::path folder_;
  void OpenManifest();
  std::ofstream manifest_;
};

}  // namespace combmap::gantry
