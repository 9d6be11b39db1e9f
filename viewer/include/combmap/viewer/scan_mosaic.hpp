#pragma once
// The latest scan stitched into one image for the debug view (docs/method.md §4.8): every tile placed at
// its (registered) camera position and blended linearly in the overlaps — each tile's weight
// falls from 1 at its centre to 0 at its border, so seams fade instead of cutting.
//
//   combmap::viewer::MosaicBuilder builder(/*px_per_mm=*/10);
//   for (const Tile& t : scan) builder.Add(t);   // keeps a downscaled copy only
//   builder.Place(positions);                     // the map's registered positions (map/positions)
//   combmap::viewer::ScanMosaic mosaic = builder.Build(/*max_image_px=*/6000);

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <opencv2/core.hpp>
#include <vector>

#include "combmap/tile.hpp"
#include "combmap/tile_positions.hpp"

namespace combmap::viewer {

struct ScanMosaic {
  cv::Mat image;                 // CV_8UC1; 255 (white) where no tile reached
  Eigen::Vector2d origin_mm{0, 0};  // hive position of the top-left corner of pixel (0, 0)
  double px_per_mm = 0;
  std::int64_t scan_id = -1;
  int tiles = 0;
  bool empty() const { return image.empty(); }
};

class MosaicBuilder {
 public:
  explicit MosaicBuilder(double px_per_mm);
  // A tile without an image is ignored. Tiles of one scan are expected; scan_id() is the last one's.
  void Add(const Tile& tile);
  // Moves the tiles to the positions a map registered them at, in that list's order; a tile the
  // list does not name (the map did not merge it) is dropped.
  void Place(const TilePositions& positions);
  // Blends what was added; an empty mosaic when nothing was. The longest side is at most
  // max_image_px (coarser than px_per_mm if the tiles span more).
  ScanMosaic Build(int max_image_px) const;
  void Clear();
  int tiles() const { return static_cast<int>(tiles_.size()); }
  std::optional<std::int64_t> scan_id() const { return scan_id_; }

 private:
  struct Placed {
    MessageKey key;
    cv::Mat image;            // downscaled to px_per_mm_
    Eigen::Vector2d top_left_mm;
    Eigen::Vector2d size_mm;
  };
  double px_per_mm_;
  std::vector<Placed> tiles_;
  std::optional<std::int64_t> scan_id_;
};

// The mosaic as PNG plus its geometry in a JSON file beside it (same name, .json), so that
// `combmap render --mosaic FILE` can draw the debug view later. Throws naming the file on failure.
void WriteMosaic(const std::filesystem::path& png, const ScanMosaic& mosaic);
ScanMosaic ReadMosaic(const std::filesystem::path& png);

}  // namespace combmap::viewer
