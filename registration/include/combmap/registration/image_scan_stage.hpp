#pragma once
// What the image registration stages (register_ncc.scan, register_sift.scan) share: they keep a
// scan's tiles, register each to its grid neighbours seen before it (left/right and up in the
// snake path) with their own pair method, and at the end of the scan refine every tile's
// position, with the global least squares (eq. 2) or, without, by chaining each tile's best pair.
//
//   class NccScan final : public combmap::registration::ImageScanStage {   // a derived stage
//    public:
//     NccScan(const Options& o, const StageContext& c)
//         : ImageScanStage([o](const Tile& f, const Tile& m) { return RegisterTilesNcc(f, m, o.ncc); },
//                          o.global_least_squares, c) {}
//   };
//
// Outputs: per tile, one `pairs` packet per neighbour it was registered to (under the tile's key);
// at the end of each scan one `positions` packet (TilePositions, keyed {scan, kWholeScan}: the
// runtime keys everything a stage emits then that way). Metrics: pair counts, invalid and
// window-edge pairs, mean score and correction, the least-squares residual, and with simulated
// tiles the Tab. 6/7 errors (odometry, pairwise, refined) in px.

#include <optional>

#include "combmap/registration/image_registration.hpp"
#include "combmap/stage.hpp"
#include "combmap/tile_positions.hpp"

namespace combmap::registration {

class COMBMAP_API ImageScanStage : public combmap::Stage {
 public:
  static constexpr Input<Tile> kTile{"tile", "the scan's tiles in scan order, camera_position_mm = odometry"};
  static constexpr Output<Correspondences> kPairs{
      "pairs", "one per neighbour pair registered: criterion image, translation to add to the moving tile, score, rejected if invalid; no cell pairs"};
  static constexpr Output<TilePositions> kPositions{
      "positions", "at the end of each scan: every tile's refined camera position (keyed scan, whole scan)"};

  void Process(const Inputs& in, Outputs& out) override;
  void EndOfScan(const ScanBoundary& scan, Outputs& out) override;

 protected:
  ImageScanStage(ScanRegistration::PairFunction register_pair, bool global_least_squares, const StageContext& context);

 private:
  void ReportPairs(const std::vector<ScanRegistration::Pair>& pairs);

  bool global_least_squares_;
  StageContext context_;
  ScanRegistration scan_;
  std::optional<std::int64_t> scan_id_;
  int side_ = 0;
  // Over the whole run.
  std::int64_t pairs_ = 0, invalid_ = 0, at_edge_ = 0;
  double score_sum_ = 0, correction_sum_mm_ = 0;
  TranslationErrorAccumulator odometry_error_, pair_error_, refined_error_;
};

}  // namespace combmap::registration
