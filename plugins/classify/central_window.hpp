#pragma once
// The central window of a tile (classify.xresnet, views: central): the part of the image nearer
// the tile's centre than any neighbour's on the gantry's grid, i.e. one step of the grid
// (footprint x (1 - tile_overlap)) around the centre, widened by a margin, and open towards the
// grid's outer sides (nothing else sees the comb there). Neighbouring tiles' windows tile the comb:
// every cell lies in one tile's window (in two to four within `margin_mm` of a window's edge),
// and there in its most central view: the whole crop inside the image, least vignetting and
// distortion. With a 0.73 overlap a cell is in ~7.6 tiles a scan and classified in ~1.2.

#include <Eigen/Core>

#include "combmap/tile.hpp"

namespace combmap::classify {

struct CentralWindowOptions {
  double tile_overlap = 0.73;  // the gantry's (gantry.sim's tile_overlap, gantry.live's overlap)
  int grid_cols = 0;           // the gantry's grid (tiles across, tiles down): its outer tiles'
  int grid_rows = 0;           // windows stay open outwards
  double margin_mm = 1.0;      // gantry repeatability and detection jitter: a cell on a window edge is kept by both
};

// [x0, x1] x [y0, y1] in the tile's pixels (infinite towards the grid's outer sides).
struct PixelWindow {
  double x0, x1, y0, y1;
  bool Contains(const Eigen::Vector2d& p_px) const { return p_px.x() >= x0 && p_px.x() <= x1 && p_px.y() >= y0 && p_px.y() <= y1; }
};

// std::invalid_argument naming the tile when its grid_row/grid_col lie outside the grid.
PixelWindow CentralWindow(const Tile& tile, const CentralWindowOptions& options);

}  // namespace combmap::classify
