#include "ncc_scan.hpp"

namespace combmap::register_ncc {

StageInfo NccScan::Info() {
  return {.name = "register_ncc.scan",
          .summary = "tile-to-tile NCC registration within a scan, refined by global least squares",
          .yaml_example = "id: register\n"
                          "stage: register_ncc.scan\n"
                          "inputs: {tile: gantry/tile}\n"
                          "params: {search_window_mm: 1.3, equalize: true, working_scale: 0.25, global_least_squares: true}",
          .inputs = {kTile},
          .outputs = {kPairs, kPositions},
          .scan_ordered = true};
}

NccScan::NccScan(const Options& options, const StageContext& context)
    : ImageScanStage([ncc = options.ncc](const Tile& fixed, const Tile& moving) {
                       return registration::RegisterTilesNcc(fixed, moving, ncc);
                     },
                     options.global_least_squares, context) {}

}  // namespace combmap::register_ncc
