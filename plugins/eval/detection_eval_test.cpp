#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <fstream>

#include "combmap/testing/conformance.hpp"
#include "detection_eval.hpp"

using combmap::Packet;

namespace {
combmap::Tile TileWithTruth() {
  combmap::Tile t;
  t.image = cv::Mat(100, 100, CV_8UC1, cv::Scalar(0));
  auto gt = std::make_shared<combmap::TileGroundTruth>();
  auto cell = [&](double x, double y, combmap::CellVisibility v, combmap::TrueCellContent content) {
    combmap::CellTruth c;
    c.centre_px = {x, y};
    c.radius_px = 5;
    c.visibility = v;
    c.content = content;
    gt->cells.push_back(c);
  };
  using V = combmap::CellVisibility;
  using C = combmap::TrueCellContent;
  cell(10, 10, V::kFullyVisible, C::kEmpty);
  cell(30, 10, V::kFullyVisible, C::kPollen);
  cell(50, 10, V::kPartiallyOccluded, C::kEgg);
  cell(70, 10, V::kFullyVisible, C::kWorkerCapped);
  cell(90, 10, V::kHiddenByBee, C::kEmpty);
  t.ground_truth = gt;
  return t;
}
combmap::Detection Det(double x, double y, double score) {
  combmap::Detection d;
  d.centre_px = {x, y};
  d.radius_px = 5;
  d.box_px = cv::Rect2d(x - 5, y - 5, 10, 10);
  d.score = static_cast<float>(score);
  return d;
}
}  // namespace

TEST_CASE("eval.detection scores detections against every cell in view, a capped cell included, per class") {
  combmap::testing::TempDir dir;
  combmap::testing::StageRunner eval("eval.detection", "", {}, dir.path());
  combmap::Detections d;
  d.cells = {Det(10, 10, 0.9), Det(30, 10, 0.8), Det(70, 10, 0.7), Det(90, 10, 0.6)};  // the last is under a bee
  eval.Process({0, 0}, {{"tile", Packet::Make(TileWithTruth())}, {"detections", Packet::Make(d)}});
  eval.EndOfStream();
  const auto m = eval.metrics().Snapshot();
  CHECK(m.at("fully_visible.recall").value == doctest::Approx(100));  // the capped cell is a target
  CHECK(m.at("fully_visible.precision").value == doctest::Approx(100.0 * 3 / 4));
  CHECK(m.at("partially_occluded.recall").value == 0);
  CHECK(m.at("any.recall").value == doctest::Approx(100.0 * 3 / 4));
  CHECK(std::filesystem::exists(dir.path() / "detection_metrics.txt"));
}

TEST_CASE("eval.detection with cells: open scores the thesis's open cells only") {
  combmap::testing::TempDir dir;
  combmap::testing::StageRunner eval("eval.detection", "{cells: open}", {}, dir.path());
  combmap::Detections d;
  d.cells = {Det(10, 10, 0.9), Det(30, 10, 0.8), Det(70, 10, 0.7)};  // the capped cell is not a target
  eval.Process({0, 0}, {{"tile", Packet::Make(TileWithTruth())}, {"detections", Packet::Make(d)}});
  eval.EndOfStream();
  const auto m = eval.metrics().Snapshot();
  CHECK(m.at("fully_visible.recall").value == doctest::Approx(100));
  CHECK(m.at("fully_visible.precision").value == doctest::Approx(100.0 * 2 / 3));
  CHECK(m.at("any.recall").value == doctest::Approx(100.0 * 2 / 3));
}

TEST_CASE("eval.detection refuses tiles without ground truth, naming the tile") {
  combmap::testing::StageRunner eval("eval.detection");
  combmap::Tile t;
  t.scan_id = 3;
  t.tile_index = 4;
  CHECK_THROWS_WITH(eval.Process({3, 4}, {{"tile", Packet::Make(t)}, {"detections", Packet::Make(combmap::Detections{})}}),
                    doctest::Contains("scan 3 tile 4 has none"));
}

TEST_CASE("eval.detection conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "eval.detection";
  spec.bad_params = {{"{score_threshold: 2}", "score_threshold"}};
  spec.make_inputs = [](std::uint64_t) {
    combmap::Detections d;
    d.cells = {Det(10, 10, 0.9)};
    return std::vector<combmap::testing::InputSet>{{{"tile", {Packet::Make(TileWithTruth())}}, {"detections", {Packet::Make(d)}}}};
  };
  COMBMAP_CHECK_CONFORMANCE(spec);
}
