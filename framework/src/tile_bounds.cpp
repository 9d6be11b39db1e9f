#include "combmap/tile_bounds.hpp"

#include <fmt/format.h>

#include <cmath>

namespace combmap {

std::string TileGeometryProblem(int width_px, int height_px, double scale_mm_per_px) {
  if (!(std::isfinite(scale_mm_per_px) && scale_mm_per_px >= kMinTileScaleMmPerPx && scale_mm_per_px <= kMaxTileScaleMmPerPx))
    return fmt::format("scale_mm_per_px = {:g} is outside [{:g}, {:g}]", scale_mm_per_px, kMinTileScaleMmPerPx,
                       kMaxTileScaleMmPerPx);
  if (width_px < kMinTileSidePx || height_px < kMinTileSidePx || width_px > kMaxTileSidePx || height_px > kMaxTileSidePx)
    return fmt::format("the image is {} x {} px; each side must be in [{}, {}] px", width_px, height_px, kMinTileSidePx,
                       kMaxTileSidePx);
  const double footprint_mm = std::max(width_px, height_px) * scale_mm_per_px;
  if (footprint_mm > kMaxTileFootprintMm)
    return fmt::format("the image covers {:.0f} mm at {:g} mm/px; a tile covers at most {:g} mm", footprint_mm,
                       scale_mm_per_px, kMaxTileFootprintMm);
  return {};
}

}  // namespace combmap
