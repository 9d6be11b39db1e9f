#pragma once
// viewer.review — a sink: saves what `combmap review` (docs/review.md) shows beside the map
// history: after every map, the scan's tiles stitched at their registered positions as a JPEG
// tile pyramid, and every detection of the scan with the map cell it belongs to and the
// classifier's output (<run>/<dir>/scan_<NNNNNN>/pyramid.json, <level>/<row>_<col>.jpg,
// observations.bin; combmap/review/scan_pyramid.hpp, observation_log.hpp).
//
//   - id: review
//     stage: viewer.review
//     inputs: {map: map/map, tile: gantry/tile, positions: map/positions,
//              detections: detect/detections, classes: classify/classes}
//     params: {px_per_mm: 12, jpeg_quality: 85}
//
// A detection belongs to the nearest cell of that scan's map whose centre lies within
// `match_radius_factor` x the cell's radius of the detection's centre (projected with the tile's
// registered position); detections no cell claims (merged away by NMS, removed as tentative) are
// counted, not saved. Each tile is downscaled to px_per_mm as it arrives and placed at its
// registered position when its scan's map comes (`positions`; without it, at its odometry): the
// full images are never held for a whole scan. Scans before the initial map (map.update emits no
// map and no positions for them) have no pyramid and no observations.

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "combmap/review/observation_log.hpp"
#include "combmap/stage.hpp"
#include "combmap/viewer/scan_mosaic.hpp"

namespace combmap::viewer {

class ReviewSink final : public Stage {
 public:
  struct Options {
    std::string dir = "review";
    double px_per_mm = 12;  // the classification crops' scale: 10.6 mm -> 128 px (docs/datasets.md)
    int tile_px = 256;
    int jpeg_quality = 85;
    int max_image_px = 12000;
    double match_radius_factor = 1.0;
    template <class V> void VisitParams(V&& v) {
      v("dir", dir, Param().Doc("folder for the pyramids and observations, relative to the run's output directory"));
      v("px_per_mm", px_per_mm, Param().Unit("px/mm").Min(1).Max(30).Doc("resolution of the pyramid's finest level"));
      v("tile_px", tile_px, Param().Unit("px").Min(64).Max(2048).Doc("side of a pyramid tile"));
      v("jpeg_quality", jpeg_quality, Param().Min(30).Max(100).Doc("JPEG quality of the pyramid tiles"));
      v("max_image_px", max_image_px,
        Param().Unit("px").Min(500).Max(60000).Doc("longest side of a stitched scan; larger scans get a coarser finest level"));
      v("match_radius_factor", match_radius_factor,
        Param().Min(0.1).Max(3).Doc("a detection belongs to a cell whose centre is within this many cell radii"));
    }
    bool IsValid(std::string* error) const;
  };
  static constexpr Input<CombMap> kMap{"map", "the map after each scan (keyed by scan)", true};
  static constexpr Input<Tile> kTile{"tile", "the scan's tiles as they come (gantry/tile)", true};
  static constexpr Input<TilePositions> kPositions{"positions", "the map's registered positions of the scan's tiles (map/positions)", true};
  static constexpr Input<Detections> kDetections{"detections", "the detections of each tile (the map's input)", true};
  static constexpr Input<CellClasses> kClasses{"classes", "the classifier's output per detection", true};
  static StageInfo Info();

  ReviewSink(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;

 private:
  struct TileDetections {
    std::shared_ptr<const Detections> detections;
    std::shared_ptr<const CellClasses> classes;
  };
  struct PlacedTile {  // a registered tile's geometry (its image goes into the mosaic)
    MessageKey key;
    Eigen::Vector2d camera_position_mm;
    double scale_mm_per_px = 0;
    Eigen::Vector2d size_px;
  };
  void Place(const TilePositions& positions);
  void SaveScan(const CombMap& map, std::int64_t scan_id);
  std::vector<review::ObservationRecord> MatchDetections(const CombMap& map, std::int64_t scan_id);

  Options options_;
  StageContext context_;
  MosaicBuilder tiles_;
  std::map<MessageKey, TileDetections> detections_;  // of scans not mapped yet
  std::vector<PlacedTile> placed_;                    // this scan's tiles (registered once placed)
};

}  // namespace combmap::viewer
