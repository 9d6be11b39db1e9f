// classify.xresnet: the model checks (missing file, wrong input size, wrong class count, wrong
// class order), crops identical to the dataset export's, one softmax per detection in order, and
// the shipped model on a simulated tile.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "combmap/classifier/cell_classifier.hpp"
#include "combmap/imaging/cell_crop.hpp"
#include "combmap/sim/datasets.hpp"
#include "combmap/sim/simulator.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/true_detections.hpp"
#include "combmap/testing/stage_runner.hpp"

namespace fs = std::filesystem;
using combmap::classifier::CellClassifier;

namespace {
const fs::path kTestData = COMBMAP_CLASSIFY_TESTDATA;
const fs::path kModel = COMBMAP_CLASSIFY_MODEL;

std::string ErrorOf(const fs::path& model) {
  try {
    CellClassifier c(model);
  } catch (const std::exception& e) {
    return e.what();
  }
  return {};
}

combmap::Tile SimulatedTile(int tile_index = 40, std::uint64_t seed = 1) {
  combmap::sim::SimulatorOptions o;
  o.seed = seed;
  o.gantry.season_days = 1;
  combmap::sim::HiveSimulator sim(o);
  return sim.RenderTile(sim.PlanScans().front(), tile_index);
}

// Detections at the true centres of the tile's cells (open or not) that lie inside the image.
combmap::Detections TrueDetections(const combmap::Tile& tile, std::size_t max_cells = 1000000) {
  return combmap::testing::TrueDetections(tile, {.open_cells_only = false, .inside_image = true, .max_cells = max_cells});
}
}  // namespace

TEST_CASE("a missing model, a wrong input size, a wrong class count or order are refused naming the file") {
  CHECK(ErrorOf(kTestData / "tiny7.onnx").empty());
  const std::string missing = ErrorOf(kTestData / "no_such_model.onnx");
  CHECK(missing.find("no_such_model.onnx") != std::string::npos);
  CHECK(missing.find("not found") != std::string::npos);

  const std::string size = ErrorOf(kTestData / "tiny7_size64.onnx");
  CHECK(size.find("tiny7_size64.onnx") != std::string::npos);
  CHECK(size.find("[N, 1, 64, 64]") != std::string::npos);

  const std::string classes = ErrorOf(kTestData / "tiny5.onnx");
  CHECK(classes.find("tiny5.onnx") != std::string::npos);
  CHECK(classes.find("outputs 5 values per crop, expected 7 classes") != std::string::npos);

  const std::string order = ErrorOf(kTestData / "tiny7_order.onnx");
  CHECK(order.find("tiny7_order.yaml") != std::string::npos);
  CHECK(order.find("classes[0] is 'larva', expected 'egg'") != std::string::npos);
}

TEST_CASE("a sidecar with a missing key or a bad value names the file and the key") {
  combmap::testing::TempDir dir;
  fs::copy_file(kTestData / "tiny7.onnx", dir.path() / "m.onnx");
  const auto write = [&](const std::string& text) { std::ofstream(dir.path() / "m.yaml") << text; };
  write("format: combmap_cell_classifier_v1\ninput_size_px: 128\ncrop_mm: 10.6\nstd: 0.2\nclasses: [egg]\n"
        "output: probabilities\n");
  const std::string missing = ErrorOf(dir.path() / "m.onnx");
  CHECK(missing.find("m.yaml") != std::string::npos);
  CHECK(missing.find("missing key 'mean'") != std::string::npos);
  write("format: combmap_cell_classifier_v1\ninput_size_px: 128\ncrop_mm: 10.6\nmean: 0.5\nstd: 0\n"
        "classes: [egg, larva, capped_brood, pollen, nectar, honey, other]\noutput: probabilities\n");
  const std::string bound = ErrorOf(dir.path() / "m.onnx");
  CHECK(bound.find("m.yaml:5") != std::string::npos);  // the line of the value
  CHECK(bound.find("'std'") != std::string::npos);
  CHECK(bound.find("must be > 0") != std::string::npos);
  write("format: combmap_classifier_v0\ninput_size_px: 128\ncrop_mm: 10.6\nmean: 0.5\nstd: 0.2\n"
        "classes: [egg, larva, capped_brood, pollen, nectar, honey, other]\noutput: probabilities\n");
  CHECK(ErrorOf(dir.path() / "m.onnx").find("combmap_cell_classifier_v1") != std::string::npos);  // the format it takes
  fs::remove(dir.path() / "m.yaml");
  CHECK(ErrorOf(dir.path() / "m.onnx").find("m.yaml not found") != std::string::npos);
}

TEST_CASE("crops of detections are the dataset export's crops: crop_mm around the centre, black outside") {
  CellClassifier net(kTestData / "tiny7.onnx");
  const combmap::Tile tile = SimulatedTile();
  combmap::Detections d = TrueDetections(tile, 3);
  REQUIRE(d.cells.size() == 3);
  combmap::Detection corner;  // centre on the image corner: three quarters of the crop are outside
  corner.centre_px = {0, 0};
  d.cells.push_back(corner);
  const auto crops = net.CropDetections(tile.image, d.cells, tile.scale_mm_per_px, 10.6);
  REQUIRE(crops.size() == 4);
  for (std::size_t i = 0; i < crops.size(); ++i) {
    CHECK(crops[i].rows == 128);
    CHECK(crops[i].cols == 128);
    const cv::Mat same = combmap::imaging::CropSquare(tile.image, d.cells[i].centre_px, 10.6 / tile.scale_mm_per_px, 128);
    CHECK(cv::countNonZero(crops[i] != same) == 0);
  }
  CHECK(cv::countNonZero(crops[3](cv::Rect(0, 0, 60, 60))) == 0);     // outside the tile: black
  CHECK(cv::countNonZero(crops[3](cv::Rect(68, 68, 60, 60))) > 3000);  // inside: the comb
}

TEST_CASE("classify.xresnet emits one softmax per detection, in the detections' order, batch size aside") {
  const combmap::Tile tile = SimulatedTile();
  const combmap::Detections d = TrueDetections(tile, 21);
  REQUIRE(d.cells.size() == 21);
  const std::string model = (kTestData / "tiny7.onnx").string();
  combmap::testing::StageRunner one("classify.xresnet", "{model: '" + model + "', batch_size: 1}");
  combmap::testing::StageRunner many("classify.xresnet", "{model: '" + model + "', batch_size: 8}");
  const auto a = one.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}, {"detections", combmap::Packet::Make(d)}});
  const auto b = many.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}, {"detections", combmap::Packet::Make(d)}});
  const auto* ca = a.Get<combmap::CellClasses>("classes");
  const auto* cb = b.Get<combmap::CellClasses>("classes");
  REQUIRE(ca != nullptr);
  REQUIRE(cb != nullptr);
  CHECK(ca->key == tile.key());
  REQUIRE(ca->probabilities.size() == d.cells.size());
  REQUIRE(cb->probabilities.size() == d.cells.size());
  // Order: each entry is that detection's crop classified alone.
  CellClassifier net(kTestData / "tiny7.onnx");
  const auto crops = net.CropDetections(tile.image, d.cells, tile.scale_mm_per_px, 10.6);
  for (std::size_t i = 0; i < d.cells.size(); ++i) {
    const auto alone = net.Classify({crops[i]}, 1).front();
    float sum = 0;
    for (int k = 0; k < combmap::kNumObservationClasses; ++k) {
      CHECK(ca->probabilities[i][k] == doctest::Approx(alone[k]).epsilon(1e-4));
      CHECK(cb->probabilities[i][k] == doctest::Approx(alone[k]).epsilon(1e-4));
      sum += ca->probabilities[i][k];
    }
    CHECK(sum == doctest::Approx(1.0).epsilon(1e-4));
  }
}

TEST_CASE("concurrent calls (a stage with concurrency 2) give the results of serial ones") {
  // cv::dnn::Net is not safe for concurrent forward passes; each call borrows its own network.
  CellClassifier net(kTestData / "tiny7.onnx");
  std::vector<cv::Mat> crops;
  for (int i = 0; i < 48; ++i)
    crops.emplace_back(net.card().input_size_px, net.card().input_size_px, CV_8UC1, cv::Scalar(3 * i));
  const auto serial = net.Classify(crops, 16);
  std::vector<std::vector<combmap::ClassProbabilities>> parallel(4);
  std::vector<std::thread> threads;
  for (auto& p : parallel) threads.emplace_back([&] { for (int r = 0; r < 5; ++r) p = net.Classify(crops, 16); });
  for (auto& t : threads) t.join();
  for (const auto& p : parallel) CHECK(p == serial);
}

TEST_CASE("classify.xresnet names a missing model in its error") {
  bool threw = false;
  try {
    combmap::testing::StageRunner r("classify.xresnet", "{model: no_such_classifier.onnx}");
  } catch (const std::exception& e) {
    threw = true;
    CHECK(std::string(e.what()).find("no_such_classifier.onnx") != std::string::npos);
  }
  CHECK(threw);
}

TEST_CASE("the shipped classifier gets most cells of a simulated tile right") {
  REQUIRE(fs::exists(kModel));
  CellClassifier net(kModel);
  // A tile of the brood nest, so that more than honey is in view.
  const combmap::Tile tile = SimulatedTile(44, 2);
  const combmap::Detections d = TrueDetections(tile);
  const auto p = net.Classify(net.CropDetections(tile.image, d.cells, tile.scale_mm_per_px, net.card().crop_mm), 64);
  int scored = 0, right = 0;
  std::size_t k = 0;
  for (const auto& c : tile.ground_truth->cells) {
    if (c.centre_px.x() < 0 || c.centre_px.y() < 0 || c.centre_px.x() >= tile.image.cols || c.centre_px.y() >= tile.image.rows)
      continue;
    const auto& probs = p[k++];
    if (c.visibility == combmap::CellVisibility::kHiddenByBee) continue;  // under a bee: no label to see
    const int argmax = static_cast<int>(std::max_element(probs.begin(), probs.end()) - probs.begin());
    ++scored;
    right += argmax == static_cast<int>(c.observation());
  }
  REQUIRE(scored > 50);
  CHECK(static_cast<double>(right) / scored >= 0.8);
}

TEST_CASE("classify.xresnet conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "classify.xresnet";
  spec.params_yaml = "{model: '" + (kTestData / "tiny7.onnx").string() + "'}";
  spec.bad_params = {{"{batch_size: 0}", "batch_size"}, {"{crop_mm: 0}", "crop_mm"}};
  spec.make_inputs = [](std::uint64_t seed) {
    const combmap::Tile tile = SimulatedTile(static_cast<int>(seed % 90));
    std::vector<combmap::testing::InputSet> in;
    in.push_back({{"tile", {combmap::Packet::Make(tile)}}, {"detections", {combmap::Packet::Make(TrueDetections(tile, 16))}}});
    return in;
  };
  spec.make_empty_input = [] {
    combmap::Tile t;
    t.image = cv::Mat(64, 64, CV_8UC1, cv::Scalar(0));
    combmap::Detections d;
    d.scale_mm_per_px = t.scale_mm_per_px;
    return combmap::testing::InputSet{{"tile", {combmap::Packet::Make(t)}}, {"detections", {combmap::Packet::Make(d)}}};
  };
  COMBMAP_CHECK_CONFORMANCE(spec);
}
