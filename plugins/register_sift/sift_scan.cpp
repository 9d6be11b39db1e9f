#include "sift_scan.hpp"

namespace combmap::register_sift {

StageInfo SiftScan::Info() {
  return {.name = "register_sift.scan",
          .summary = "tile-to-tile SIFT registration (histogram voting) within a scan, refined by global least squares",
          .yaml_example = "id: register\n"
                          "stage: register_sift.scan\n"
                          "inputs: {tile: gantry/tile}\n"
                          "params: {search_window_mm: 1.3, max_scale_ratio: 1.5, vote_bin_mm: 0.134, global_least_squares: true}",
          .inputs = {kTile},
          .outputs = {kPairs, kPositions},
          .scan_ordered = true};
}

SiftScan::SiftScan(const Options& options, const StageContext& context)
    : ImageScanStage([sift = options.sift](const Tile& fixed, const Tile& moving) {
                       return registration::RegisterTilesSift(fixed, moving, sift);
                     },
                     options.global_least_squares, context) {}

}  // namespace combmap::register_sift
