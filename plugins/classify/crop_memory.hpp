#pragma once
// What classify.xresnet remembers per gantry stop (reuse_unchanged: true): the crops it answered at
// the stop's last scan, each as the cell's window (window_mm square around the detection, reduced
// to thumbnail_px) with the probabilities and when the net last ran on it. At the next scan a
// detection near a remembered one in the same stop's tile, where the new tile's window at the
// remembered place hardly differs from the remembered one, and whose remembered answer is confident
// and recent, gets the remembered probabilities without a forward pass. The stage decides this
// before the map has the scan (it knows neither the cell nor its belief), so the test is on what
// the net looks at: if the cell looks the same, its class is the same, whichever cell it is.
//
// Why the same pixels and not the odometry: the gantry returns to the same commanded stop each
// scan; its odometry error is in the position it reports (gantry.sim: true stops on the grid, the
// reported position off by the scan's offset), so correcting by the reported difference would
// move the search by up to twice the offset. search_mm covers the detections' jitter (~0.5 mm
// between scans) and the stop's repeatability; a stop whose view moved more finds its cells
// changed and classifies them, which costs time, not accuracy.
// Why the cell's window and not the whole 10.6 mm crop: bees (a third of the comb in gantry.sim's
// week) walk over some neighbour of nearly every cell between two scans; over the cell's own
// opening less often. What changes a class can be small (an egg: ~2 x 8 thumbnail pixels), hence
// the 0.18 mm pixels and the largest block difference, not the mean.

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <tuple>
#include <vector>

#include <opencv2/core.hpp>

#include "combmap/cell_observation.hpp"
#include "combmap/tile.hpp"

namespace combmap::classify {

struct CropMemoryOptions {
  int thumbnail_px = 24;          // thumbnail side (the window, area-averaged): 0.18 mm a pixel, an egg ~2 x 8
  double window_mm = 4.4;         // the square compared: the cell's opening, not the neighbours bees walk over
  double max_difference = 0.8;    // largest mean |difference| of the contrast-normalised thumbnails in any 4 x 4 block
  double min_probability = 0.95;  // the remembered answer's largest probability at least this
  double search_mm = 2.0;         // a remembered crop this near the new one's centre (tile pixels x scale)
  double max_age_days = 2.0;      // the net ran on the remembered crop at most this long before
  int max_stops = 4096;           // stops remembered (sides x grid); the stop seen longest ago goes first
};

// The window around a point of a tile reduced to thumbnail_px^2 grey levels, with its mean and
// contrast (normalised on compare).
struct Thumbnail {
  std::vector<std::uint8_t> pixels;
  float mean = 0, inv_std = 0;  // inv_std 0: a flat window
};

// The change test: the largest mean |a - b| over 4 x 4-pixel blocks of the two thumbnails, each
// normalised to zero mean and unit contrast (the per-tile gain drops out). A block, not the whole
// thumbnail: what changes a cell's class (an egg laid, a capping) can be small against the window.
double ThumbnailDifference(const Thumbnail& a, const Thumbnail& b, int thumbnail_px);

struct RememberedCrop {
  // Where the net last saw it, in the stop's tile: the new tile is cut at the same place (not at
  // the new detection's centre, which jitters by ~0.5 mm), and a reused crop keeps it, with the
  // thumbnail and time of that forward pass, so that slow change adds up to a new pass.
  Eigen::Vector2d centre_px{0, 0};
  Thumbnail thumbnail;
  ClassProbabilities probabilities{};
  double classified_days = 0;  // the tile's time_days when the net ran
};

class CropMemory {
 public:
  explicit CropMemory(const CropMemoryOptions& options) : options_(options) {}

  // The tile's window around a point, as remembered and compared.
  Thumbnail ThumbnailAt(const Tile& tile, const Eigen::Vector2d& centre_px) const;

  // For each detection of this tile (centres in its pixels): the remembered crop of the same stop
  // (side, grid row, column) from an earlier scan within search_mm that looks most like it, and
  // whether its answer may be reused (unchanged, confident, recent). `stop` keeps the stop's
  // memory alive while the caller reads it.
  struct Recall {
    std::shared_ptr<const std::vector<RememberedCrop>> stop;
    std::vector<const RememberedCrop*> nearest;  // per detection; null: none within search_mm
    std::vector<double> difference;              // per detection: ThumbnailDifference to `nearest`
    std::vector<bool> reuse;                     // per detection
  };
  Recall Look(const Tile& tile, const std::vector<Eigen::Vector2d>& centres_px) const;

  // The stop's memory becomes this scan's crops (unless a later scan's is already there).
  void Remember(const Tile& tile, std::vector<RememberedCrop> crops);

  std::size_t stops() const;
  std::size_t bytes() const;  // thumbnails and answers held

 private:
  using StopKey = std::tuple<int, int, int>;  // side, grid row, grid column
  struct Stop {
    std::int64_t scan_id = 0;
    std::shared_ptr<const std::vector<RememberedCrop>> crops;
  };
  static StopKey KeyOf(const Tile& tile) { return {tile.side, tile.grid_row, tile.grid_col}; }

  CropMemoryOptions options_;
  mutable std::mutex mutex_;  // the stage runs two calls at a time
  std::map<StopKey, Stop> stops_;
};

}  // namespace combmap::classify
