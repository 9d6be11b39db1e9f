#include "truth_stage.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "combmap/classified.hpp"

namespace combmap::classify {

StageInfo TrueClassClassifier::Info() {
  return {.name = "classify.truth",
          .summary = "the simulator's true class per detection, one-hot (the classifier's ceiling; simulated tiles only)",
          .yaml_example = "id: classify\n"
                          "stage: classify.truth\n"
                          "inputs: {tile: gantry/tile, detections: lattice/detections}\n"
                          "params: {match_radius_share: 0.5}",
          .inputs = {kTile, kDetections},
          .outputs = {kClasses}};
}

TrueClassClassifier::TrueClassClassifier(const Options& options, const StageContext& context)
    : options_(options), context_(context) {}

namespace {

// The true cell nearest to `centre_px` within the share of its radius, or nullptr.
const CellTruth* MatchingTrueCell(const TileGroundTruth& truth, const Eigen::Vector2d& centre_px, double radius_share) {
  const CellTruth* best = nullptr;
  double best_px = std::numeric_limits<double>::infinity();
  for (const CellTruth& cell : truth.cells) {
    const double d = (cell.centre_px - centre_px).norm();
    if (d <= radius_share * cell.radius_px && d < best_px) best = &cell, best_px = d;
  }
  return best;
}

}  // namespace

std::vector<ClassProbabilities> TrueClasses(const TileGroundTruth& truth, const Detections& detections,
                                            double tile_px_per_detection_px, double match_radius_share) {
  std::vector<ClassProbabilities> classes(detections.cells.size(), ClassProbabilities{});
  for (std::size_t i = 0; i < detections.cells.size(); ++i) {
    const CellTruth* cell = MatchingTrueCell(truth, detections.cells[i].centre_px * tile_px_per_detection_px, match_radius_share);
    if (cell && cell->visibility != CellVisibility::kHiddenByBee) classes[i][static_cast<int>(cell->observation())] = 1;
  }
  return classes;
}

void TrueClassClassifier::Process(const Inputs& in, Outputs& out) {
  const Tile& tile = *in.Get(kTile);
  const Detections& detections = *in.Get(kDetections);
  if (!tile.ground_truth)
    throw std::runtime_error(fmt::format(
        "classify.truth: tile {} of scan {} has no ground truth: the true class needs simulated tiles (gantry.sim)",
        tile.key().tile, tile.key().scan));
  const double detection_scale = detections.scale_mm_per_px > 0 ? detections.scale_mm_per_px : tile.scale_mm_per_px;
  CellClasses classes;
  classes.key = detections.key;
  classes.probabilities =
      TrueClasses(*tile.ground_truth, detections, detection_scale / tile.scale_mm_per_px, options_.match_radius_share);
  if (context_.metrics) {
    const auto matched = static_cast<std::size_t>(std::count_if(classes.probabilities.begin(), classes.probabilities.end(), IsClassified));
    context_.metrics->Add("detections_classified", static_cast<double>(matched));
    context_.metrics->Add("detections_not_classified", static_cast<double>(detections.cells.size() - matched));
  }
  out.Emit(kClasses, std::move(classes));
}

}  // namespace combmap::classify
