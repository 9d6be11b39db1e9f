#pragma once
// viewer.pictures — a sink: draws the map pictures of docs/method.md §4.8 (map_pictures.hpp) into the
// run's output directory, after every scan (`<view>_scan_<NNNNNN>.png`, NNNNNN = the scan id, as
// in the map history) or once at the end (`<view>.png`). For the debug view it keeps the latest
// scan's tiles, downscaled to the picture's resolution, and stitches them; the stitched scan is
// also saved as mosaic.png (+ mosaic.json) so `combmap render --mosaic` can redraw it.
//
//   - id: pictures
//     stage: viewer.pictures
//     inputs: {map: map/map, tile: gantry/tile, positions: map/positions}
//     params: {views: [spatial, semantic, debug], write: each_scan, px_per_mm: 10}
//
// Every input is optional so that tiles (keyed by tile) and maps (keyed by scan) each reach the
// stage on their own keys; without `map` nothing is drawn, without `tile` the debug view has no
// scan images under the map. Tiles are downscaled as they come and placed at the map's
// registered positions (`positions`; without it, at their odometry) when the scan's map arrives.
//
// With write: end it resumes (docs/runtime.md, "Resume"): the latest map and stitched scan are
// kept in <output>/resume/<id>/, so a run resumed after its last scan still draws them.

#include <memory>
#include <string>
#include <vector>

#include "combmap/scan_journal.hpp"
#include "combmap/stage.hpp"
#include "combmap/viewer/map_pictures.hpp"
#include "combmap/viewer/picture_options.hpp"
#include "combmap/viewer/scan_mosaic.hpp"

namespace combmap::viewer {

class MapPictures final : public Stage {
 public:
  struct Options {
    std::string dir = "pictures";
    std::vector<std::string> views = {"spatial", "semantic", "debug"};
    std::string write = "each_scan";
    bool save_mosaic = true;
    PictureOptions picture;
    template <class V> void VisitParams(V&& v) {
      v("dir", dir, Param().Doc("folder for the pictures, relative to the run's output directory"));
      v("views", views, Param().OneOf({"spatial", "semantic", "debug"}).Doc("which pictures to draw"));
      v("write", write, Param().OneOf({"each_scan", "end"}).Doc("draw after every scan's map, or only the last map at the end"));
      v("save_mosaic", save_mosaic, Param().Doc("also save the latest stitched scan as mosaic.png + mosaic.json (debug view)"));
      picture.VisitParams(v);
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Input<CombMap> kMap{"map", "the map after each scan (keyed by scan)", true};
  static constexpr Input<Tile> kTile{"tile", "the scan's tiles as they come (debug view; gantry/tile)", true};
  static constexpr Input<TilePositions> kPositions{"positions", "the map's registered positions of the scan's tiles (map/positions)", true};
  static StageInfo Info();

  MapPictures(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;
  void EndOfStream(Outputs& out) override;
  bool Resumable() const override { return options_.write == "end"; }
  std::optional<std::int64_t> CheckpointedScan() const override;
  void RestoreCheckpoint(std::int64_t scan_id) override;

 private:
  void SaveLatest() const;
  void Draw(const CombMap& map, std::int64_t scan_id, const std::string& suffix);

  Options options_;
  StageContext context_;
  std::vector<View> views_;
  bool debug_ = false;
  MosaicBuilder tiles_;
  ScanMosaic mosaic_;  // of the latest map's scan
  std::shared_ptr<const CombMap> latest_;
  std::int64_t latest_scan_ = -1;
  std::int64_t pictures_ = 0;
  ScanJournal journal_;
};

}  // namespace combmap::viewer
