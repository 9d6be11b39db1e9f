#include "central_window.hpp"

#include <fmt/format.h>

#include <limits>
#include <stdexcept>

namespace combmap::classify {

PixelWindow CentralWindow(const Tile& tile, const CentralWindowOptions& o) {
  if (tile.grid_col < 0 || tile.grid_col >= o.grid_cols || tile.grid_row < 0 || tile.grid_row >= o.grid_rows)
    throw std::invalid_argument(fmt::format(
        "classify.xresnet: tile {} is at grid row {} col {}, outside grid_cols x grid_rows = {} x {} "
        "(set them to the gantry's grid)",
        tile.key().ToString(), tile.grid_row, tile.grid_col, o.grid_cols, o.grid_rows));
  if (!(tile.scale_mm_per_px > 0))
    throw std::invalid_argument(fmt::format("classify.xresnet: tile {} has scale_mm_per_px {}", tile.key().ToString(), tile.scale_mm_per_px));
  constexpr double kOpen = std::numeric_limits<double>::infinity();
  const double margin_px = o.margin_mm / tile.scale_mm_per_px;
  // Half a grid step each way from the centre: the neighbours' centres are one step away.
  const double half_w = 0.5 * tile.image.cols * (1 - o.tile_overlap) + margin_px;
  const double half_h = 0.5 * tile.image.rows * (1 - o.tile_overlap) + margin_px;
  const double cx = 0.5 * tile.image.cols, cy = 0.5 * tile.image.rows;
  return {tile.grid_col == 0 ? -kOpen : cx - half_w, tile.grid_col == o.grid_cols - 1 ? kOpen : cx + half_w,
          tile.grid_row == 0 ? -kOpen : cy - half_h, tile.grid_row == o.grid_rows - 1 ? kOpen : cy + half_h};
}

}  // namespace combmap::classify
