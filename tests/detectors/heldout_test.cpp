// The shipped detectors on tiles of a world no model trained on (issue 19): YOLO
// (models/cell_yolo.onnx) and Faster R-CNN (models/cell_frcnn_r18.*) run from their plugins with
// their default YAML, as in a pipeline, and are scored by the eval.detection stage against the
// cells each was trained to find (YOLO every cell, open or capped; Faster R-CNN open cells) — the
// figures of their cards' "held-out world 103".
#include <doctest/doctest.h>

#include <map>
#include <string>
#include <vector>

#include "combmap/cell_truth.hpp"
#include "combmap/sim/simulator.hpp"
#include "combmap/testing/stage_runner.hpp"

namespace {

// Six tiles of world 103's first scan (held out: docs/datasets.md "Worlds"), from the 30 the
// cards' second table scores: the brood nest's row and the stores above it.
const std::vector<combmap::Tile>& HeldOutTiles() {
  static const std::vector<combmap::Tile> tiles = [] {
    combmap::sim::SimulatorOptions o;
    o.seed = 103;
    o.gantry.season_days = 1;
    combmap::sim::HiveSimulator sim(o);
    const auto plan = sim.PlanScans().front();
    std::vector<combmap::Tile> v;
    for (int tile_index : {12, 18, 36, 42, 48, 54}) v.push_back(sim.RenderTile(plan, tile_index));
    return v;
  }();
  return tiles;
}

// eval.detection's figures (%, AP50 per class; P/R of any class at IoU 0.5, score >= 0.5) for a
// detector stage on the held-out tiles.
std::map<std::string, double> ScoreOnHeldOutTiles(const std::string& detector_stage, const std::string& cells) {
  combmap::testing::TempDir dir;
  combmap::testing::StageRunner detector(detector_stage);
  combmap::testing::StageRunner eval("eval.detection", "{cells: " + cells + "}", {}, dir.path());
  for (const combmap::Tile& tile : HeldOutTiles()) {
    const auto out = detector.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}});
    const auto* d = out.Get<combmap::Detections>("detections");
    REQUIRE(d != nullptr);
    eval.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}, {"detections", combmap::Packet::Make(*d)}});
  }
  eval.EndOfStream();
  std::map<std::string, double> figures;
  for (const auto& [name, metric] : eval.metrics().Snapshot()) figures[name] = metric.value;
  return figures;
}

struct CardFigures {
  std::string stage;
  std::string cells;  // the truth it is scored on: "all" (open and capped) or "open"
  double ap50_fully_visible, ap50_partially_occluded, precision, recall;  // %, world 103
};

int OpenCells(const std::vector<combmap::Tile>& tiles) {
  int n = 0;
  for (const auto& t : tiles)
    for (const auto& c : t.ground_truth->cells) n += combmap::OpenInView(c) ? 1 : 0;
  return n;
}

}  // namespace

// The cards' held-out figures (models/cell_yolo.md, models/cell_frcnn_r18.md: world 103, 30
// tiles). Six of those tiles hold 537 open cells (more with the capped ones), so each bound is the card's
// figure less 5 points for the small sample (as shipped these six tiles measure within 3.3 points
// of the 30 tiles' figures). A detector whose model, resampling or decoding breaks falls below.
TEST_CASE("the shipped detectors score on a held-out world's cells what their cards say" * doctest::test_suite("slow")) {
  constexpr double kSmallSampleMargin = 5;
  REQUIRE(OpenCells(HeldOutTiles()) > 400);
  for (const CardFigures& card : {CardFigures{"detect_yolo.onnx", "all", 92.9, 79.3, 92.3, 87.3},
                                  CardFigures{"detect_frcnn.onnx", "open", 91.1, 86.3, 91.6, 93.3}}) {
    CAPTURE(card.stage);
    const auto f = ScoreOnHeldOutTiles(card.stage, card.cells);
    MESSAGE(card.stage << " on " << card.cells << " cells: AP50 " << f.at("fully_visible.ap50") << " / "
                       << f.at("partially_occluded.ap50") << ", P " << f.at("any.precision") << ", R " << f.at("any.recall"));
    CHECK(f.at("fully_visible.ap50") >= card.ap50_fully_visible - kSmallSampleMargin);
    CHECK(f.at("partially_occluded.ap50") >= card.ap50_partially_occluded - kSmallSampleMargin);
    CHECK(f.at("any.precision") >= card.precision - kSmallSampleMargin);
    CHECK(f.at("any.recall") >= card.recall - kSmallSampleMargin);
  }
}
