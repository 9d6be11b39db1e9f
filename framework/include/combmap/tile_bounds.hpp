#pragma once
// What a source accepts as a tile (docs/recordings.md, "Bounds of a tile"): a scale or size
// outside these is a broken recording, not a comb (the method's camera sees ~0.067 mm/px and
// ~100 mm of comb a tile). Sources skip such a tile, with the reason TileGeometryProblem gives,
// before any stage allocates for it.

#include <string>

#include "combmap/export.hpp"

namespace combmap {

inline constexpr double kMinTileScaleMmPerPx = 0.005;
inline constexpr double kMaxTileScaleMmPerPx = 0.5;
inline constexpr int kMinTileSidePx = 16;
inline constexpr int kMaxTileSidePx = 16384;
inline constexpr double kMaxTileFootprintMm = 1000;

// "" when an image of this size at this scale is within the bounds, else why not.
COMBMAP_API std::string TileGeometryProblem(int width_px, int height_px, double scale_mm_per_px);

}  // namespace combmap
