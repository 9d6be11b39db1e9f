// eval.map: the map scored against the tiles' ground truth after every scan — the map frame
// anchored at the first tile's odometry error (wider than half a cell pitch here, where a
// nearest-cell alignment alone would snap to the neighbours), cells counted as ever visible once
// any tile saw them open, tentative cells not scored, one CSV row per scan, the truth and anchor
// written for `combmap eval map`.
#include <doctest/doctest.h>

#include <fstream>
#include <string>
#include <vector>

#include "combmap/eval/map_metrics.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/stage_runner.hpp"

namespace fs = std::filesystem;
using combmap::CellVisibility;
using combmap::CombMap;
using combmap::ObservationClass;
using combmap::Packet;
using combmap::TrueCellContent;

namespace {

constexpr double kPitchMm = 5.4;
constexpr int kCells = 10;
// The odometry error of every tile: over half a pitch, so only the anchor finds the right cells.
const Eigen::Vector2d kOdometryErrorMm{3.1, 0.0};

// Neighbouring cells hold different things, so a map matched to its neighbours scores wrong classes.
TrueCellContent ContentOf(int i) {
  constexpr TrueCellContent kCycle[] = {TrueCellContent::kEgg, TrueCellContent::kPollen, TrueCellContent::kNectar};
  return kCycle[i % 3];
}

// One tile of scan `scan` seeing a row of kCells cells 1..10 at x = i * pitch; cells 9 and 10
// are capped in scan 0 and cell 10 still in scan 1, cell 9 open then.
combmap::Tile TileOfScan(std::int64_t scan) {
  combmap::Tile t;
  t.scan_id = scan;
  t.tile_index = 0;
  t.time_days = static_cast<double>(scan);
  auto gt = std::make_shared<combmap::TileGroundTruth>();
  gt->true_camera_position_mm = {25, 0};
  t.camera_position_mm = gt->true_camera_position_mm + kOdometryErrorMm;
  for (int i = 0; i < kCells; ++i) {
    combmap::CellTruth c;
    c.cell_id = i + 1;
    c.centre_mm = {i * kPitchMm, 0};
    c.radius_mm = 2.4;
    const bool capped = c.cell_id == 10 || (c.cell_id == 9 && scan == 0);
    c.content = capped ? TrueCellContent::kWorkerCapped : ContentOf(i);
    c.visibility = CellVisibility::kFullyVisible;  // a capped cell is in view like any other (issue 14)
    gt->cells.push_back(c);
  }
  t.ground_truth = gt;
  return t;
}

// A map in the odometry frame: cells 1..6 where they truly are (plus 0.1 mm), cell 6 with a wrong
// class, one spurious cell far from any true cell and one tentative cell on cell 7.
CombMap MapOfScan(std::int64_t scan) {
  CombMap map;
  map.time_days = static_cast<double>(scan);
  map.last_scan_id = scan;
  map.scans = scan + 1;
  auto cell = [&](std::int64_t id, const Eigen::Vector2d& true_mm, ObservationClass predicted) {
    combmap::Cell c;
    c.id = id;
    c.position_mm = true_mm + kOdometryErrorMm + Eigen::Vector2d(0.1, 0);
    c.summary.predicted_class = predicted;
    c.class_probabilities[static_cast<int>(predicted)] = 1;
    c.last_observed_days = map.time_days;
    return c;
  };
  for (int i = 0; i < 6; ++i) {
    const auto truth = combmap::ObservationOf(ContentOf(i));
    map.cells.push_back(cell(i + 1, {i * kPitchMm, 0}, i == 5 ? ObservationClass::kLarva : truth));
  }
  map.cells.push_back(cell(100, {20 * kPitchMm, 30}, ObservationClass::kHoney));  // spurious
  auto tentative = cell(101, {6 * kPitchMm, 0}, combmap::ObservationOf(ContentOf(6)));
  tentative.confirmed = false;
  map.cells.push_back(tentative);
  return map;
}

int CsvRows(const fs::path& file) {
  std::ifstream in(file);
  REQUIRE(in);
  int rows = 0;
  for (std::string line; std::getline(in, line);) rows += !line.empty();
  return rows - 1;  // the header
}

}  // namespace

TEST_CASE("eval.map scores every scan's map against the truth seen so far, anchored at the first tile") {
  combmap::testing::TempDir dir;
  combmap::testing::StageRunner eval("eval.map", "", {}, dir.path());
  for (std::int64_t scan = 0; scan < 2; ++scan) {
    eval.Process({scan, 0}, {{"tile", Packet::Make(TileOfScan(scan))}});
    eval.Process({scan, combmap::MessageKey::kWholeScan}, {{"map", Packet::Make(MapOfScan(scan))}});
    const auto m = eval.metrics().Snapshot();
    CAPTURE(scan);
    // Every cell is in view, capped or not: 6 of the 10 mapped. Seen open: cells 1-8 in scan 0,
    // cell 9 too once it is open (scan 1).
    CHECK(m.at("coverage").value == doctest::Approx(100.0 * 6 / 10));
    CHECK(m.at("open_coverage").value == doctest::Approx(100.0 * 6 / (scan == 0 ? 8 : 9)));
    // 7 confirmed cells scored (the tentative one is not), one of them spurious.
    CHECK(m.at("spurious").value == doctest::Approx(100.0 / 7));
    // Every mapped cell is 0.1 mm off the same way: part of the map's global offset, removed.
    CHECK(m.at("median_error_mm").value < 1e-6);
    // 5 of the 6 matched cells have their class: the anchor put them on their own cells.
    CHECK(m.at("recent_accuracy").value == doctest::Approx(100.0 * 5 / 6));
  }
  eval.EndOfStream();
  CHECK(CsvRows(dir.path() / "map_metrics.csv") == 2);
  CHECK(fs::exists(dir.path() / "map_metrics.txt"));
  const auto truth = combmap::eval::ReadTruthCsv(dir.path() / "true_cells.csv");
  REQUIRE(truth.size() == kCells);
  CHECK(truth[8].ever_visible_open);
  CHECK(truth[9].ever_visible);  // capped throughout, in view all the same
  CHECK_FALSE(truth[9].ever_visible_open);
  const Eigen::Vector2d anchor = combmap::eval::ReadMapAnchorCsv(dir.path() / combmap::eval::kMapAnchorFileName);
  CHECK((anchor - kOdometryErrorMm).norm() < 1e-6);
}

TEST_CASE("eval.map without the first tile's anchor would match the neighbours: the anchor is what scores the classes") {
  // The same map scored by the library without the prior offset: the nearest-cell median snaps
  // the map one cell over, so its classes no longer fit.
  combmap::testing::TempDir dir;
  combmap::testing::StageRunner eval("eval.map", "", {}, dir.path());
  eval.Process({0, 0}, {{"tile", Packet::Make(TileOfScan(0))}});
  eval.Process({0, combmap::MessageKey::kWholeScan}, {{"map", Packet::Make(MapOfScan(0))}});
  eval.EndOfStream();
  const auto truth = combmap::eval::ReadTruthCsv(dir.path() / "true_cells.csv");
  const auto unanchored = combmap::eval::EvaluateMap(MapOfScan(0), truth);
  CHECK(unanchored.recent_accuracy() < 0.5);
  CHECK(eval.metrics().Snapshot().at("recent_accuracy").value > 80);
}

TEST_CASE("eval.map refuses tiles without ground truth, naming the tile") {
  combmap::testing::StageRunner eval("eval.map");
  combmap::Tile t;
  t.scan_id = 3;
  t.tile_index = 4;
  CHECK_THROWS_WITH(eval.Process({3, 4}, {{"tile", Packet::Make(t)}}),
                    doctest::Contains("has no ground truth: eval.map needs simulated tiles"));
}

TEST_CASE("eval.map conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "eval.map";
  spec.bad_params = {{"{match_distance_mm: 0}", "match_distance_mm"}, {"{recent_days: -1}", "recent_days"}};
  spec.make_inputs = [](std::uint64_t) {
    std::vector<combmap::testing::InputSet> in;
    in.push_back({{"tile", {Packet::Make(TileOfScan(0))}}});
    in.push_back({{"map", {Packet::Make(MapOfScan(0))}}});
    return in;
  };
  spec.make_empty_input = [] { return combmap::testing::InputSet{{"map", {Packet::Make(CombMap{})}}}; };
  COMBMAP_CHECK_CONFORMANCE(spec);
}
