// classify.xresnet: the model checks (missing file, wrong input size, wrong class count, wrong
// class order), crops identical to the dataset export's, one softmax per detection in order,
// views: central (the central windows of a scan cover the comb once; outside its window a detection
// is left unclassified), reuse_unchanged (an unchanged stop's cells answered from memory, a changed
// cell, another stop or side, an old or unsure answer classified again, the stop bound), and both
// shipped models on cells of a held-out world.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <fstream>
#include <thread>

#include "central_window.hpp"
#include "crop_memory.hpp"
#include "combmap/classified.hpp"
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

combmap::Tile SimulatedTile(int tile_index = 40) {
  combmap::sim::SimulatorOptions o;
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

TEST_CASE("the central windows of a scan's tiles cover the comb once; with the margin, one to four times") {
  // The simulator's grid (gantry.sim's defaults: 0.73 overlap over 420 x 220 mm), with small
  // images of the same footprint; windows are in the tiles' pixels, so the true positions decide.
  constexpr double kScale = 0.067 * 6;
  const cv::Size image(320, 180);
  const auto grid = combmap::sim::SnakePath({0, 0, 420, 220}, image.width * kScale, image.height * kScale, 0.73);
  REQUIRE(grid.cols == 10);
  REQUIRE(grid.rows == 9);
  std::vector<combmap::Tile> tiles;
  for (const auto& planned : grid.tiles) {
    combmap::Tile t;
    t.tile_index = planned.tile_index;
    t.grid_row = planned.grid_row;
    t.grid_col = planned.grid_col;
    t.camera_position_mm = planned.true_position_mm;
    t.scale_mm_per_px = kScale;
    t.image = cv::Mat(image, CV_8UC1, cv::Scalar(0));
    tiles.push_back(t);
  }
  for (const double margin_mm : {0.0, 1.0}) {
    CAPTURE(margin_mm);
    const combmap::classify::CentralWindowOptions o{.tile_overlap = 0.73, .grid_cols = 10, .grid_rows = 9, .margin_mm = margin_mm};
    std::vector<combmap::classify::PixelWindow> windows;
    for (const auto& t : tiles) windows.push_back(combmap::classify::CentralWindow(t, o));
    int points = 0, in_view_total = 0, classified_total = 0, corner_band = 0;
    // Points off the windows' edges (irrational steps), over the whole region, the outer bands included.
    for (double y = 0.31; y < 220; y += 1.7 * std::sqrt(2.0)) {
      for (double x = 0.29; x < 420; x += 1.9 * std::sqrt(3.0)) {
        const Eigen::Vector2d p_mm(x, y);
        int in_view = 0, classified = 0;
        for (std::size_t k = 0; k < tiles.size(); ++k) {
          const Eigen::Vector2d px = tiles[k].HiveToPixel_px(p_mm);
          if (px.x() < 0 || px.y() < 0 || px.x() > image.width || px.y() > image.height) continue;
          ++in_view;
          if (windows[k].Contains(px)) ++classified;
        }
        if (in_view == 0) continue;  // outside every tile
        ++points;
        in_view_total += in_view;
        classified_total += classified;
        if (x < 40 && y < 20) ++corner_band;  // seen by the corner tile's outer band only
        if (margin_mm == 0) REQUIRE(classified == 1);
        else REQUIRE((classified >= 1 && classified <= 4));
      }
    }
    REQUIRE(points > 10000);
    CHECK(corner_band > 50);
    const double views = static_cast<double>(in_view_total) / points, classified = static_cast<double>(classified_total) / points;
    MESSAGE("margin " << margin_mm << " mm: a point in " << views << " tiles, classified in " << classified);
    CHECK(views > 5);
    CHECK(classified < (margin_mm == 0 ? 1.0001 : 1.3));
  }
}

TEST_CASE("views: central classifies the detections in the central window as views: all does, and no other") {
  const combmap::Tile tile = SimulatedTile(43);  // row 4 of the default 10 x 9 grid: an inner tile
  const combmap::Detections d = TrueDetections(tile);
  const std::string model = (kTestData / "tiny7.onnx").string();
  combmap::testing::StageRunner all("classify.xresnet", "{model: '" + model + "'}");
  combmap::testing::StageRunner central(
      "classify.xresnet", "{model: '" + model + "', views: central, tile_overlap: 0.73, grid_cols: 10, grid_rows: 9, central_margin_mm: 0.5}");
  const std::map<std::string, combmap::Packet> in{{"tile", combmap::Packet::Make(tile)}, {"detections", combmap::Packet::Make(d)}};
  const auto a = all.Process(tile.key(), in);
  const auto c = central.Process(tile.key(), in);
  const auto& pa = a.Get<combmap::CellClasses>("classes")->probabilities;
  const auto& pc = c.Get<combmap::CellClasses>("classes")->probabilities;
  REQUIRE(pa.size() == d.cells.size());
  REQUIRE(pc.size() == d.cells.size());
  // One grid step (0.27 of the image) around the centre, plus 0.5 mm.
  const double half_w = 0.5 * 0.27 * tile.image.cols + 0.5 / tile.scale_mm_per_px;
  const double half_h = 0.5 * 0.27 * tile.image.rows + 0.5 / tile.scale_mm_per_px;
  int inside = 0, outside = 0;
  for (std::size_t i = 0; i < d.cells.size(); ++i) {
    const Eigen::Vector2d off = (d.cells[i].centre_px - Eigen::Vector2d(tile.image.cols / 2.0, tile.image.rows / 2.0)).cwiseAbs();
    if (off.x() <= half_w && off.y() <= half_h) {
      ++inside;
      CHECK(combmap::IsClassified(pc[i]));
      for (int k = 0; k < combmap::kNumObservationClasses; ++k) CHECK(pc[i][k] == doctest::Approx(pa[i][k]).epsilon(1e-5));
    } else {
      ++outside;
      CHECK_FALSE(combmap::IsClassified(pc[i]));
    }
  }
  MESSAGE(inside << " detections classified, " << outside << " left to other views");
  CHECK(inside > 10);
  CHECK(outside > 5 * inside);
  // The grid's outer tiles keep their outer band: tile 0 is the top-left corner.
  const combmap::Tile corner = SimulatedTile(0);
  const combmap::Detections dc = TrueDetections(corner);
  const auto cc = central.Process(corner.key(), {{"tile", combmap::Packet::Make(corner)}, {"detections", combmap::Packet::Make(dc)}});
  int outer_band = 0;  // left of or above the inner window: no other tile's window holds them
  for (std::size_t i = 0; i < dc.cells.size(); ++i) {
    const Eigen::Vector2d p = dc.cells[i].centre_px;
    const bool left_or_above = p.x() < corner.image.cols / 2.0 - half_w || p.y() < corner.image.rows / 2.0 - half_h;
    const bool right_or_below = p.x() > corner.image.cols / 2.0 + half_w || p.y() > corner.image.rows / 2.0 + half_h;
    if (left_or_above && !right_or_below) {
      ++outer_band;
      CHECK(combmap::IsClassified(cc.Get<combmap::CellClasses>("classes")->probabilities[i]));
    }
  }
  CHECK(outer_band > 20);
}

TEST_CASE("views: central refuses a tile outside the grid it was given, naming the tile and the parameters") {
  combmap::Tile tile = SimulatedTile(43);
  tile.grid_col = 12;
  combmap::testing::StageRunner central("classify.xresnet", "{model: '" + (kTestData / "tiny7.onnx").string() +
                                                                "', views: central, grid_cols: 10, grid_rows: 9}");
  std::string error;
  try {
    central.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}, {"detections", combmap::Packet::Make(TrueDetections(tile, 5))}});
  } catch (const std::exception& e) {
    error = e.what();
  }
  CHECK(error.find("tile 43") != std::string::npos);
  CHECK(error.find("grid_cols x grid_rows = 10 x 9") != std::string::npos);
}

TEST_CASE("views: central says when the scans' tiles span less than the grid it was given") {
  const std::string model = (kTestData / "tiny7.onnx").string();
  for (const int rows : {9, 12}) {
    CAPTURE(rows);
    combmap::testing::StageRunner central(
        "classify.xresnet", "{model: '" + model + "', views: central, grid_cols: 10, grid_rows: " + std::to_string(rows) + "}");
    for (const int index : {9, 85}) {  // row 0's last column, row 8 (the default grid's last)
      const combmap::Tile tile = SimulatedTile(index);
      central.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}, {"detections", combmap::Packet::Make(TrueDetections(tile, 3))}});
    }
    central.EndOfScan({});
    CHECK(central.metrics().Snapshot().count("grid_seen_smaller") == (rows == 12 ? 1u : 0u));
  }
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

namespace {
// Tiles of world 104, held out (no model trained on it: docs/datasets.md "Worlds"): on days 0, 3,
// 6 and 9 a tile of the brood nest and one of the stores above it, so that eggs, larvae, capped
// brood, pollen, honey and empty cells are all in view.
const std::vector<combmap::Tile>& HeldOutTiles() {
  static const std::vector<combmap::Tile> tiles = [] {
    combmap::sim::SimulatorOptions o;
    o.seed = 104;
    o.gantry.season_days = 10;
    o.gantry.scans_per_day = 1;
    combmap::sim::HiveSimulator sim(o);
    const auto plans = sim.PlanScans();
    std::vector<combmap::Tile> v;
    for (const auto& [scan, tile_index] : {std::pair{0, 44}, {0, 12}, {3, 34}, {3, 17}, {6, 46}, {6, 15}, {9, 54}, {9, 13}})
      v.push_back(sim.RenderTile(plans.at(scan), tile_index));
    return v;
  }();
  return tiles;
}

struct HeldOutScore {
  int cells = 0, right = 0;
  std::array<int, combmap::kNumObservationClasses> cells_of_class{}, right_of_class{};
  double accuracy() const { return cells > 0 ? static_cast<double>(right) / cells : 0; }
};

// The held-out tiles through classify.xresnet as a pipeline runs it (its default crop_mm, batch
// size), fed the true cell centres; scored like the card's test split: every cell not under a
// bee whose crop lies inside the tile (the export's most central views).
HeldOutScore ScoreOnHeldOutWorld(const fs::path& model) {
  combmap::testing::StageRunner stage("classify.xresnet", "{model: '" + model.string() + "'}");
  const double crop_mm = CellClassifier(model).card().crop_mm;
  HeldOutScore s;
  for (const combmap::Tile& tile : HeldOutTiles()) {
    std::map<std::int64_t, const combmap::CellTruth*> truth;
    for (const auto& c : tile.ground_truth->cells) truth[c.cell_id] = &c;
    const double half_px = crop_mm / 2 / tile.scale_mm_per_px;
    std::vector<std::int64_t> all_ids;
    const combmap::Detections all =
        combmap::testing::TrueDetections(tile, {.open_cells_only = false, .inside_image = true}, &all_ids);
    combmap::Detections d = all;
    d.cells.clear();
    std::vector<const combmap::CellTruth*> kept;
    for (std::size_t i = 0; i < all.cells.size(); ++i) {
      const combmap::CellTruth& c = *truth.at(all_ids[i]);
      const auto& p = c.centre_px;
      if (c.visibility == combmap::CellVisibility::kHiddenByBee) continue;  // under a bee: no label to see
      if (p.x() < half_px || p.y() < half_px || p.x() > tile.image.cols - half_px || p.y() > tile.image.rows - half_px)
        continue;
      d.cells.push_back(all.cells[i]);
      kept.push_back(&c);
    }
    const auto out = stage.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}, {"detections", combmap::Packet::Make(d)}});
    const auto* classes = out.Get<combmap::CellClasses>("classes");
    REQUIRE(classes != nullptr);
    REQUIRE(classes->probabilities.size() == kept.size());
    for (std::size_t i = 0; i < kept.size(); ++i) {
      const auto& probs = classes->probabilities[i];
      const int predicted = static_cast<int>(std::max_element(probs.begin(), probs.end()) - probs.begin());
      const int true_class = static_cast<int>(kept[i]->observation());
      ++s.cells;
      ++s.cells_of_class[true_class];
      s.right += predicted == true_class;
      s.right_of_class[true_class] += predicted == true_class;
    }
  }
  return s;
}
}  // namespace

// The card (models/cell_classifier.md, "Held-out world 104") measured each net on world 104's
// classification export (30,517 crops): 99.3 % of crops right (w32) and 98.7 % (w16), every class
// but nectar at >= 98.3 % (w32, egg) and >= 97.0 % (w16, egg) recall; on world 11's test split,
// the world they trained on, they had 99.4 / 99.3 % macro recall. The ~1,200 cells here are a
// small sample of that world, so each bound is the card's figure less three binomial standard
// errors of the sample (a model as good as its card falls below about once in 700 samples), per
// class for every class with >= 50 cells here. A wrong crop scale (1.2x: 96.8 / 96.1 % of cells,
// pollen 86 / 90 %), normalisation or class order, or a broken model falls below it.
struct CardHeldOut {
  std::string model;
  double accuracy, lowest_class_recall;  // world 104's export, the classes other than nectar
};

double LessThreeStandardErrors(double p, int n) { return p - 3 * std::sqrt(p * (1 - p) / n); }

TEST_CASE("the shipped classifiers get the cells of a held-out world right at their card's accuracy" *
          doctest::test_suite("slow")) {
  for (const CardHeldOut& card : {CardHeldOut{"cell_classifier.onnx", 0.993, 0.983}, CardHeldOut{"cell_classifier_w16.onnx", 0.987, 0.970}}) {
    CAPTURE(card.model);
    const fs::path model = kModel.parent_path() / card.model;
    REQUIRE(fs::exists(model));
    const HeldOutScore s = ScoreOnHeldOutWorld(model);
    std::string per_class;
    for (int k = 0; k < combmap::kNumObservationClasses; ++k)
      per_class += " " + std::to_string(s.right_of_class[k]) + "/" + std::to_string(s.cells_of_class[k]);
    MESSAGE(card.model << ": " << s.right << " of " << s.cells << " cells of world 104 right; per class (egg..other)" << per_class);
    REQUIRE(s.cells > 1000);
    CHECK(s.accuracy() >= LessThreeStandardErrors(card.accuracy, s.cells));
    int classes_scored = 0;
    for (int k = 0; k < combmap::kNumObservationClasses; ++k) {
      if (s.cells_of_class[k] < 50) continue;
      CAPTURE(k);
      ++classes_scored;
      CHECK(static_cast<double>(s.right_of_class[k]) / s.cells_of_class[k] >=
            LessThreeStandardErrors(card.lowest_class_recall, s.cells_of_class[k]));
    }
    CHECK(classes_scored >= 6);  // egg, larva, capped brood, pollen, honey, other: only nectar is rare
  }
}

namespace {
// reuse_unchanged on the tiny net (its answers are not confident: the probability gate is opened
// where a test is about the change test, the stop or the age).
std::string ReuseParams(const std::string& extra = "") {
  return "{model: '" + (kTestData / "tiny7.onnx").string() + "', reuse_unchanged: true" + extra + "}";
}

double MetricOf(combmap::testing::StageRunner& r, const std::string& name) {
  const auto m = r.metrics().Snapshot();
  return m.count(name) ? m.at(name).value : 0;
}

const std::vector<combmap::ClassProbabilities>& ProbabilitiesOf(const combmap::testing::Emitted& e) {
  return e.Get<combmap::CellClasses>("classes")->probabilities;
}

combmap::testing::Emitted ProcessTile(combmap::testing::StageRunner& r, const combmap::Tile& tile, const combmap::Detections& d) {
  return r.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}, {"detections", combmap::Packet::Make(d)}});
}

// The same stop at the next scan, half a day later, with the same pixels.
combmap::Tile NextScan(combmap::Tile tile) {
  tile.scan_id += 1;
  tile.time_days += 0.5;
  return tile;
}
}  // namespace

TEST_CASE("reuse_unchanged: an unchanged tile at the next scan is answered from memory, no forward pass") {
  const combmap::Tile tile = SimulatedTile(43);
  const combmap::Detections d = TrueDetections(tile);
  combmap::testing::StageRunner stage("classify.xresnet", ReuseParams(", reuse_min_probability: 0"));
  const auto first = ProbabilitiesOf(ProcessTile(stage, tile, d));
  CHECK(MetricOf(stage, "detections_forwarded") == d.cells.size());
  CHECK(MetricOf(stage, "detections_reused") == 0);
  // The same tile again in the same scan: memory is for later scans only.
  ProcessTile(stage, tile, d);
  CHECK(MetricOf(stage, "detections_forwarded") == 2 * d.cells.size());
  // Next scan, the exposure 10 % up (the per-tile gain): the thumbnails are contrast-normalised.
  combmap::Tile brighter = NextScan(tile);
  brighter.image = tile.image.clone();
  brighter.image.convertTo(brighter.image, -1, 1.1, 0);
  const auto second = ProbabilitiesOf(ProcessTile(stage, brighter, d));
  CHECK(MetricOf(stage, "detections_forwarded") == 2 * d.cells.size());  // none more
  CHECK(MetricOf(stage, "detections_reused") == d.cells.size());
  CHECK(second == first);
  // The net on the brighter tile gives other numbers: the answers above are the remembered ones.
  combmap::testing::StageRunner plain("classify.xresnet", "{model: '" + (kTestData / "tiny7.onnx").string() + "'}");
  CHECK(ProbabilitiesOf(ProcessTile(plain, brighter, d)) != first);
  stage.EndOfScan({});
  CHECK(MetricOf(stage, "reuse_stops") == 1);
  CHECK(MetricOf(stage, "reuse_memory_bytes") >= d.cells.size() * 24 * 24);
  CHECK(MetricOf(stage, "reuse_memory_bytes") < d.cells.size() * 1024);
}

TEST_CASE("reuse_unchanged: a different stop or side never reuses another's memory; old or unsure answers are not reused") {
  const combmap::Tile tile = SimulatedTile(43);
  const combmap::Detections d = TrueDetections(tile, 30);
  for (const std::string what : {"column", "side", "age", "probability"}) {
    CAPTURE(what);
    combmap::testing::StageRunner stage(
        "classify.xresnet", ReuseParams(what == "probability" ? "" : ", reuse_min_probability: 0, reuse_max_age_days: 1"));
    ProcessTile(stage, tile, d);
    combmap::Tile next = NextScan(tile);
    if (what == "column") next.grid_col += 1;  // the same pixels at another stop
    if (what == "side") next.side = 1;
    if (what == "age") next.time_days += 0.75;  // 1.25 days after the forward pass
    ProcessTile(stage, next, d);
    CHECK(MetricOf(stage, "detections_reused") == 0);
    CHECK(MetricOf(stage, "detections_forwarded") == 2 * d.cells.size());
  }
}

TEST_CASE("reuse_unchanged: a cell whose content changed is classified again, an unchanged one mostly not") {
  // A bee-free comb rendered at one stop three days apart: brood develops (eggs hatch, larvae
  // grow and are capped), stores fill. Every cell whose class changed must go through the net.
  combmap::sim::SimulatorOptions o;
  o.seed = 104;
  o.gantry.season_days = 4;
  o.render.bee_coverage = 0;
  combmap::sim::HiveSimulator sim(o);
  const auto plans = sim.PlanScans();
  combmap::testing::StageRunner stage("classify.xresnet", ReuseParams(", reuse_min_probability: 0, reuse_max_age_days: 10"));
  CellClassifier net(kTestData / "tiny7.onnx");
  std::map<std::int64_t, std::pair<int, combmap::ClassProbabilities>> before;  // cell id: class, answer
  int changed = 0, changed_forwarded = 0, unchanged = 0, unchanged_reused = 0;
  std::size_t last = plans.size() - 1;
  while (plans[last].side != 0) --last;  // the sides' scans alternate
  for (const std::size_t scan : {std::size_t{0}, last}) {
    const combmap::Tile tile = sim.RenderTile(plans.at(scan), 44);  // in the brood nest
    std::vector<std::int64_t> ids;
    const combmap::Detections d = combmap::testing::TrueDetections(tile, {.open_cells_only = false, .inside_image = true}, &ids);
    std::map<std::int64_t, int> class_of;
    for (const auto& c : tile.ground_truth->cells) class_of[c.cell_id] = static_cast<int>(c.observation());
    const auto p = ProbabilitiesOf(ProcessTile(stage, tile, d));
    const auto crops = net.CropDetections(tile.image, d.cells, tile.scale_mm_per_px, 10.6);
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (scan == 0) {
        before[ids[i]] = {class_of.at(ids[i]), p[i]};
        continue;
      }
      const auto it = before.find(ids[i]);
      if (it == before.end()) continue;
      if (it->second.first != class_of.at(ids[i])) {
        ++changed;
        changed_forwarded += p[i] == net.Classify({crops[i]}, 1).front();  // the net's answer on the new crop
      } else {
        ++unchanged;
        unchanged_reused += p[i] == it->second.second;
      }
    }
  }
  MESSAGE(changed << " cells changed class (" << changed_forwarded << " classified again), " << unchanged
                  << " did not (" << unchanged_reused << " answered from memory)");
  REQUIRE(changed >= 20);
  CHECK(changed_forwarded == changed);
  CHECK(unchanged_reused > 0.5 * unchanged);
}

TEST_CASE("reuse_unchanged: the memory holds reuse_max_stops stops, the one seen longest ago forgotten first") {
  combmap::testing::StageRunner stage("classify.xresnet", ReuseParams(", reuse_min_probability: 0, reuse_max_stops: 2"));
  const combmap::Tile tile = SimulatedTile(43);
  const combmap::Detections d = TrueDetections(tile, 10);
  for (int col = 0; col < 3; ++col) {  // scans 0, 1, 2 at stops in columns 0, 1, 2
    combmap::Tile t = tile;
    t.scan_id = col;
    t.grid_col = col;
    ProcessTile(stage, t, d);
  }
  stage.EndOfScan({});
  CHECK(MetricOf(stage, "reuse_stops") == 2);
  combmap::Tile again = tile;  // column 0 was forgotten, column 2 is remembered
  again.scan_id = 3;
  again.grid_col = 0;
  ProcessTile(stage, again, d);
  CHECK(MetricOf(stage, "detections_reused") == 0);
  again.grid_col = 2;
  ProcessTile(stage, again, d);
  CHECK(MetricOf(stage, "detections_reused") == d.cells.size());
}

TEST_CASE("classify.xresnet conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "classify.xresnet";
  spec.params_yaml = "{model: '" + (kTestData / "tiny7.onnx").string() + "'}";
  spec.bad_params = {{"{batch_size: 0}", "batch_size"},
                     {"{crop_mm: 0}", "crop_mm"},
                     {"{views: middle}", "views"},
                     {"{views: central}", "grid_cols"},
                     {"{views: central, grid_cols: 10, grid_rows: 9, tile_overlap: 1.5}", "tile_overlap"},
                     {"{reuse_thumbnail_px: 2}", "reuse_thumbnail_px"},
                     {"{reuse_min_probability: 1.5}", "reuse_min_probability"},
                     {"{reuse_max_stops: 0}", "reuse_max_stops"}};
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

