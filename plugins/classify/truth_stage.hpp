#pragma once
// classify.truth — the simulator's true class of every detected cell, as a one-hot class vector:
// the classifier's ceiling. Fed to map.update in place of classify.xresnet, it shows how much of a
// pipeline metric (e.g. the class accuracy of cells unseen for a day, docs/filter.md) the filter
// and the map could reach with a perfect classifier, so a target is weighed against what any
// classifier could give. A detection is the true cell whose centre lies within
// `match_radius_share` of that cell's radius; a detection on no true cell (a false detection) and
// a cell the truth says a bee hides get all-zero probabilities, which the map does not fuse
// (combmap/classified.hpp). Needs tiles with ground truth (gantry.sim): a tile without it is an
// error that names the tile.
//
//   - id: classify
//     stage: classify.truth
//     inputs: {tile: gantry/tile, detections: lattice/detections}
//     params: {match_radius_share: 0.5}

#include "combmap/stage.hpp"
#include "combmap/tile.hpp"

namespace combmap::classify {

struct TrueClassOptions {
  double match_radius_share = 0.5;
  template <class V>
  void VisitParams(V&& v) {
    v("match_radius_share", match_radius_share,
      Param().Above(0).Max(2).Doc("a detection within this share of a true cell's radius of its centre is that cell"));
  }
};

class TrueClassClassifier final : public Stage {
 public:
  using Options = TrueClassOptions;
  static constexpr Input<Tile> kTile{"tile", "the tile the detections were found in, with its ground truth"};
  static constexpr Input<Detections> kDetections{"detections", "cells to classify"};
  static constexpr Output<CellClasses> kClasses{"classes", "one-hot true class per detection (all zero: no true cell, or hidden)"};
  static StageInfo Info();

  TrueClassClassifier(const Options& options, const StageContext& context);
  void Process(const Inputs& in, Outputs& out) override;

 private:
  Options options_;
  StageContext context_;
};

// The one-hot true class of each detection (all zero where none matches or a bee hides it);
// `tile_px_per_detection_px` maps detection pixels into the tile's (1 when the scales agree).
std::vector<ClassProbabilities> TrueClasses(const TileGroundTruth& truth, const Detections& detections,
                                            double tile_px_per_detection_px, double match_radius_share);

}  // namespace combmap::classify
