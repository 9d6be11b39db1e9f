// detect_yolo.onnx: window planning, the errors a wrong model gives, and the shipped model on
// simulated tiles of a world it was not trained on (seed 11; training used seed 1).
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "combmap/cell_truth.hpp"
#include "combmap/model_path.hpp"
#include "combmap/sim/simulator.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/stage_runner.hpp"
#include "yolo_detector.hpp"

using combmap::Tile;
using combmap::detect_yolo::YoloCellDetector;
using combmap::detect_yolo::YoloOptions;

namespace {
const std::filesystem::path kTestData = std::filesystem::path(COMBMAP_DETECT_YOLO_TESTDATA);

Tile SimulatedTile(int width_px, int height_px, double bees, int tile_index = 40) {
  combmap::sim::SimulatorOptions o;
  o.seed = 11;
  o.render.image_width_px = width_px;
  o.render.image_height_px = height_px;
  o.render.bee_coverage = bees;
  o.gantry.season_days = 1;
  combmap::sim::HiveSimulator sim(o);
  const auto plan = sim.PlanScans().front();
  return sim.RenderTile(plan, std::min(tile_index, static_cast<int>(plan.tiles.size()) - 1));
}

struct Score {
  double recall = 0, precision = 0, class_accuracy = 0;
};
// Recall of the cells in view, open or capped (either class), over every detection, and, at the
// thesis's operating point (score >= 0.5), precision — a detection whose centre lies within half
// a radius of a cell in view is right — and the share of the right ones given the cell's class.
Score Evaluate(const Tile& tile, const std::vector<combmap::Detection>& dets) {
  int open = 0, found = 0, right = 0, right_class = 0;
  for (const auto& c : tile.ground_truth->cells) {
    if (!combmap::InView(c)) continue;  // the shipped model finds every cell, open or capped
    ++open;
    for (const auto& d : dets) {
      if ((d.centre_px - c.centre_px).norm() < 0.5 * c.radius_px) {
        ++found;
        break;
      }
    }
  }
  int confident = 0;
  for (const auto& d : dets) {
    if (d.score < 0.5f) continue;
    ++confident;
    for (const auto& c : tile.ground_truth->cells) {
      const bool full = c.visibility == combmap::CellVisibility::kFullyVisible;
      if (!combmap::InView(c)) continue;
      if ((d.centre_px - c.centre_px).norm() < 0.5 * c.radius_px) {
        ++right;
        right_class += (d.detection_class == combmap::DetectionClass::kFullyVisible) == full;
        break;
      }
    }
  }
  REQUIRE(open > 0);
  return {static_cast<double>(found) / open, confident == 0 ? 0.0 : static_cast<double>(right) / confident,
          right == 0 ? 0.0 : static_cast<double>(right_class) / right};
}

std::string ErrorOf(const std::filesystem::path& model, const YoloOptions& options) {
  try {
    YoloCellDetector detector(model, options);
  } catch (const std::exception& e) {
    return e.what();
  }
  return {};
}

YoloCellDetector ShippedModel(const YoloOptions& options = {}) {
  return YoloCellDetector(combmap::ResolveModelPath(std::filesystem::path(), options.model), options);
}
}  // namespace

TEST_CASE("detect_yolo names the file for a missing model, a wrong layout, a class count and an input size that do not fit") {
  YoloOptions o;
  o.input_width_px = 64;
  o.input_height_px = 64;
  CHECK(ErrorOf(kTestData / "tiny_nc2_64.onnx", o).empty());
  CHECK(ErrorOf(kTestData / "no_such_model.onnx", o).find("no_such_model.onnx") != std::string::npos);
  const std::string raw = ErrorOf(kTestData / "tiny_raw_64.onnx", o);
  CHECK(raw.find("tiny_raw_64.onnx") != std::string::npos);
  CHECK(raw.find("[1, N, 5 + nc]") != std::string::npos);
  const std::string nc3 = ErrorOf(kTestData / "tiny_nc3_64.onnx", o);
  CHECK(nc3.find("has 3 classes") != std::string::npos);
  CHECK(nc3.find("num_classes = 2") != std::string::npos);
  o.input_width_px = 128;
  const std::string size = ErrorOf(kTestData / "tiny_nc2_64.onnx", o);
  CHECK(size.find("tiny_nc2_64.onnx") != std::string::npos);
  CHECK(size.find("input_width_px") != std::string::npos);
  // a file that is not ONNX at all
  CHECK(ErrorOf(kTestData / "../yolo_detector.cpp", o).find("not an ONNX model") != std::string::npos);
}

TEST_CASE("detect_yolo finds the cells of a 1920 x 1080 tile with bees and tells partial from full") {
  const Tile tile = SimulatedTile(1920, 1080, 0.35);
  const auto dets = ShippedModel().Detect(tile.image, tile.scale_mm_per_px);
  const Score s = Evaluate(tile, dets);
  CAPTURE(dets.size());
  // centre within half a radius is stricter than IoU 0.5 for cells the border cuts (their box is
  // clipped); models/cell_yolo.md has the COCO figures
  CHECK(s.recall >= 0.9);
  CHECK(s.precision >= 0.75);
  CHECK(s.class_accuracy >= 0.8);
  for (std::size_t i = 0; i < dets.size(); ++i)
    for (std::size_t j = i + 1; j < dets.size(); ++j) CHECK(combmap::IoU(dets[i].box_px, dets[j].box_px) <= 0.3 + 1e-9);
}

TEST_CASE("detect_yolo merges overlapping windows of a large tile without losing or doubling cells") {
  // 3840 x 2160 px at 67 um/px is 1536 x 864 at the working scale: 3 x 2 windows of 768 x 448.
  const Tile tile = SimulatedTile(3840, 2160, 0.35, 12);
  const auto dets = ShippedModel().Detect(tile.image, tile.scale_mm_per_px);
  const Score s = Evaluate(tile, dets);
  CHECK(s.recall >= 0.9);
  CHECK(s.precision >= 0.75);
  for (std::size_t i = 0; i < dets.size(); ++i)
    for (std::size_t j = i + 1; j < dets.size(); ++j)
      CHECK((dets[i].centre_px - dets[j].centre_px).norm() > 0.5 * dets[i].radius_px);
}

TEST_CASE("detect_yolo resamples by the tile's scale: a zoomed-in tile gives the same cells in its own pixels") {
  // The same comb area at 33.5 um/px (twice the pixels) must give twice the coordinates.
  Tile coarse = SimulatedTile(1920, 1080, 0.0);
  Tile fine = coarse;
  cv::resize(coarse.image, fine.image, cv::Size(), 2, 2, cv::INTER_LINEAR);
  fine.scale_mm_per_px = coarse.scale_mm_per_px / 2;
  const auto detector = ShippedModel();
  const auto a = detector.Detect(coarse.image, coarse.scale_mm_per_px);
  const auto b = detector.Detect(fine.image, fine.scale_mm_per_px);
  REQUIRE(a.size() > 50);
  CHECK(std::abs(static_cast<double>(b.size()) - a.size()) <= 0.05 * a.size());
  int matched = 0;
  for (const auto& d : a)
    for (const auto& e : b)
      if ((e.centre_px / 2 - d.centre_px).norm() < 0.25 * d.radius_px) {
        ++matched;
        break;
      }
  CHECK(matched >= 0.95 * a.size());
}

TEST_CASE("detect_yolo.onnx loads through the registry and emits detections for the tile's key") {
  combmap::testing::StageRunner yolo("detect_yolo.onnx", "{confidence_threshold: 0.25}");
  Tile tile = SimulatedTile(1920, 1080, 0.35);
  tile.scan_id = 4;
  tile.tile_index = 7;
  const auto out = yolo.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}});
  const auto* d = out.Get<combmap::Detections>("detections");
  REQUIRE(d != nullptr);
  CHECK(d->key == tile.key());
  CHECK(d->scale_mm_per_px == tile.scale_mm_per_px);
  CHECK(d->cells.size() > 50);
  for (const auto& c : d->cells) CHECK(c.score >= 0.25f);
  // a model that is not there stops the pipeline when it is built, naming every place tried
  try {
    combmap::testing::StageRunner missing("detect_yolo.onnx", "{model: no_such_model.onnx}");
    FAIL("a missing model was accepted");
  } catch (const std::exception& e) {
    CHECK(std::string(e.what()).find("no_such_model.onnx") != std::string::npos);
  }
}

TEST_CASE("detect_yolo.onnx conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "detect_yolo.onnx";
  spec.bad_params = {{"{input_width_px: 100}", "input_width_px"},
                     {"{confidence_threshold: 1.5}", "confidence_threshold"},
                     {"{window_overlap_mm: 80}", "window_overlap_mm"}};
  spec.make_inputs = [](std::uint64_t seed) {
    std::vector<combmap::testing::InputSet> in;
    in.push_back({{"tile", {combmap::Packet::Make(SimulatedTile(1920, 1080, 0.2, static_cast<int>(seed % 90)))}}});
    return in;
  };
  spec.make_empty_input = [] { return combmap::testing::InputSet{{"tile", {combmap::Packet::Make(Tile{})}}}; };
  COMBMAP_CHECK_CONFORMANCE(spec);
}
