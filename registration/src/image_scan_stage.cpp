#include "combmap/registration/image_scan_stage.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace combmap::registration {

ImageScanStage::ImageScanStage(ScanRegistration::PairFunction register_pair, bool global_least_squares,
                               const StageContext& context)
    : global_least_squares_(global_least_squares), context_(context), scan_(std::move(register_pair)) {}

void ImageScanStage::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  if (scan_id_ && *scan_id_ != tile.scan_id) {
    // The runtime ends every scan before the next one starts; anything else would mix two scans'
    // odometry offsets in one least squares.
    throw std::invalid_argument(fmt::format("{} arrived before the end of scan {}", tile.key().ToString(), *scan_id_));
  }
  scan_id_ = tile.scan_id;
  side_ = tile.side;
  const auto pairs = scan_.Add(tile);
  for (const auto& p : pairs) out.Emit(kPairs, ToCorrespondences(scan_.tiles()[p.fixed], tile, p.result));
  ReportPairs(pairs);
}

void ImageScanStage::ReportPairs(const std::vector<ScanRegistration::Pair>& pairs) {
  auto& m = *context_.metrics;
  for (const auto& p : pairs) {
    ++pairs_;
    at_edge_ += p.result.at_window_edge;
    if (!p.result.valid) {
      ++invalid_;
      continue;
    }
    score_sum_ += p.result.score;
    correction_sum_mm_ += p.result.translation_mm.norm();
  }
  const double valid = static_cast<double>(pairs_ - invalid_);
  m.Set("pairs", static_cast<double>(pairs_), "count", "neighbour pairs registered");
  m.Set("pairs_invalid", static_cast<double>(invalid_), "count", "pairs without a registration (no overlap, below min score / votes)");
  m.Set("pairs_at_window_edge", static_cast<double>(at_edge_), "count", "pairs whose best shift lies on the search window's border (invalid by default)");
  if (valid > 0) {
    m.Set("mean_score", score_sum_ / valid, "", "mean NCC peak or SIFT votes of the valid pairs");
    m.Set("mean_correction_mm", correction_sum_mm_ / valid, "mm", "mean length of the translation applied to the odometry");
  }
}

void ImageScanStage::EndOfScan(const ScanBoundary& boundary, Outputs& out) {
  if (scan_.tiles().empty()) return;
  const auto positions = scan_.Positions(global_least_squares_);
  TilePositions result;
  result.scan_id = scan_id_.value_or(boundary.scan_id);
  result.side = side_;
  result.least_squares = global_least_squares_;
  std::vector<bool> linked(scan_.tiles().size(), false);
  for (const auto& p : scan_.pairs()) {
    if (p.result.valid) linked[p.fixed] = linked[p.moving] = true;
  }
  for (std::size_t i = 0; i < positions.size(); ++i) {
    const Tile& t = scan_.tiles()[i];
    result.tiles.push_back({.key = t.key(),
                            .grid_row = t.grid_row,
                            .grid_col = t.grid_col,
                            .odometry_mm = t.camera_position_mm,
                            .camera_position_mm = positions[i],
                            .registered = linked[i]});
  }
  auto& m = *context_.metrics;
  m.Set("residual_rms_mm", OffsetResidualRms_mm(positions, scan_.Offsets()), "mm",
        "last scan: RMS of the measured pair offsets against the refined positions");
  ScoreScanAgainstTruth(scan_, positions, &odometry_error_, &pair_error_, &refined_error_);
  const auto odometry = odometry_error_.Row("odometry", false);
  if (odometry.pairs > 0) {
    const auto pairwise = pair_error_.Row("pairwise", false), refined = refined_error_.Row("refined", global_least_squares_);
    m.Set("odometry_error_x_px", odometry.x.mean_px, "px", "simulated tiles: mean |error| of neighbours' relative odometry, x");
    m.Set("odometry_error_y_px", odometry.y.mean_px, "px", "simulated tiles: mean |error| of neighbours' relative odometry, y");
    m.Set("pair_error_x_px", pairwise.x.mean_px, "px", "simulated tiles: mean |error| of the pairwise registrations, x");
    m.Set("pair_error_y_px", pairwise.y.mean_px, "px", "simulated tiles: mean |error| of the pairwise registrations, y");
    m.Set("refined_error_x_px", refined.x.mean_px, "px", "simulated tiles: mean |error| of neighbours' refined relative positions, x");
    m.Set("refined_error_y_px", refined.y.mean_px, "px", "simulated tiles: mean |error| of neighbours' refined relative positions, y");
  }
  out.Emit(kPositions, std::move(result));
  scan_.Clear();
  scan_id_.reset();
}

}  // namespace combmap::registration
