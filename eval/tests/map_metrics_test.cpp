// Map metrics on hand-made maps with known answers.
#include <doctest/doctest.h>

#include "combmap/eval/map_metrics.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>

using combmap::CombMap;
using combmap::ObservationClass;
using combmap::eval::EvaluateMap;
using combmap::eval::TrueCellState;

namespace {
std::vector<TrueCellState> Lattice(int n) {
  std::vector<TrueCellState> t;
  for (int i = 0; i < n; ++i) {
    TrueCellState s;
    s.cell_id = i;
    s.centre_mm = {5.4 * (i % 10), 5.4 * (i / 10)};
    s.observation = i % 2 ? ObservationClass::kHoney : ObservationClass::kLarva;
    s.ever_visible = i < n - 10;  // the last row was never visible
    s.ever_visible_open = s.ever_visible && s.observation != ObservationClass::kHoney;  // honey is capped
    s.in_view_now = true;
    t.push_back(s);
  }
  return t;
}
}  // namespace

TEST_CASE("a shifted copy of the truth is fully covered, with the shift reported and zero error") {
  const auto truth = Lattice(100);
  CombMap map;
  map.time_days = 10;
  for (int i = 0; i < 90; ++i) {
    combmap::Cell c;
    c.id = i;
    c.position_mm = truth[i].centre_mm + Eigen::Vector2d(2.0, -1.0);
    c.summary.predicted_class = truth[i].observation;
    c.class_probabilities[static_cast<int>(truth[i].observation)] = 1;
    c.last_observed_days = i < 45 ? 9.5 : 5;  // half recent, half predicted
    map.cells.push_back(c);
  }
  const auto m = EvaluateMap(map, truth);
  CHECK(m.map_offset_mm.x() == doctest::Approx(2.0));
  CHECK(m.map_offset_mm.y() == doctest::Approx(-1.0));
  CHECK(m.ever_visible_cells == 90);
  CHECK(m.coverage() == doctest::Approx(1.0));
  CHECK(m.spurious_cells == 0);
  CHECK(m.median_error_mm == doctest::Approx(0).epsilon(1e-9));
  CHECK(m.recent_cells == 45);
  CHECK(m.predicted_cells == 45);
  CHECK(m.recent_accuracy() == doctest::Approx(1.0));
  CHECK(m.expected_count[static_cast<int>(ObservationClass::kHoney)] == doctest::Approx(45));
  CHECK(m.true_count[static_cast<int>(ObservationClass::kHoney)] == 50);
  CHECK(*m.count_error(static_cast<int>(ObservationClass::kHoney)) == doctest::Approx(0.1));
  CHECK(!m.count_error(static_cast<int>(ObservationClass::kEgg)));  // no true egg: no error to state
  CHECK(m.ever_open_cells == 45);
  CHECK(m.open_coverage() == doctest::Approx(1.0));
  CHECK(m.capped_cells == 45);
  CHECK(m.capped_accuracy() == doctest::Approx(1.0));
}

TEST_CASE("missing, spurious, duplicated and misplaced cells are counted as such") {
  const auto truth = Lattice(20);
  CombMap map;
  for (int i = 0; i < 8; ++i) {  // 8 of the 10 ever-visible cells
    combmap::Cell c;
    c.id = i;
    c.position_mm = truth[i].centre_mm + Eigen::Vector2d(i == 0 ? 0.5 : 0.0, 0);
    c.summary.predicted_class = i < 4 ? truth[i].observation : ObservationClass::kEgg;
    map.cells.push_back(c);
  }
  combmap::Cell dup;  // a second cell on cell 1: only one can be it
  dup.id = 100;
  dup.position_mm = truth[1].centre_mm + Eigen::Vector2d(0.2, 0);
  map.cells.push_back(dup);
  combmap::Cell far;  // between cells, beyond the match distance
  far.id = 101;
  far.position_mm = {2.7, 2.7};
  map.cells.push_back(far);
  const auto m = EvaluateMap(map, truth);
  CHECK(m.ever_visible_mapped == 8);
  CHECK(m.coverage() == doctest::Approx(0.8));
  CHECK(m.spurious_cells == 2);
  // Each spurious cell is listed with its nearest true cell: the duplicate beside mapped cell 1,
  // the far one nearest to a true cell more than the match distance away.
  REQUIRE(m.spurious.size() == 2);
  const auto& listed_dup = m.spurious[0].map_cell_id == 100 ? m.spurious[0] : m.spurious[1];
  const auto& listed_far = m.spurious[0].map_cell_id == 101 ? m.spurious[0] : m.spurious[1];
  CHECK(listed_dup.map_cell_id == 100);
  CHECK(listed_dup.nearest_true_id == truth[1].cell_id);
  CHECK(listed_dup.nearest_true_mapped);
  CHECK(listed_dup.nearest_true_mm < 0.3);
  CHECK(listed_far.map_cell_id == 101);
  CHECK(listed_far.nearest_true_mm > 1.3);
  // ... and written one row each, after the header, by `combmap eval map --spurious`'s writer.
  const auto csv = std::filesystem::temp_directory_path() / ("combmap_spurious_" + std::to_string(::getpid()) + ".csv");
  WriteSpuriousCellsCsv(csv, m);
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  CHECK(line.rfind("map_cell_id,x_mm,y_mm,nearest_true_mm,nearest_true_id,nearest_true_mapped", 0) == 0);
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  CHECK(rows == 2);
  std::filesystem::remove(csv);
  CHECK(m.p95_error_mm == doctest::Approx(0.5));
  CHECK(m.recent_cells == 8);
  CHECK(m.recent_correct == 4);
  // Capped (honey) cells count for all-cell coverage, not for the open-cell figure.
  CHECK(m.ever_open_cells == 5);
  CHECK(m.ever_open_mapped == 4);
  CHECK(m.capped_cells == 4);  // cells 1, 3, 5, 7
  CHECK(m.capped_correct == 2);
}

TEST_CASE("a map anchored more than half a cell off is scored right only with its anchor error") {
  const auto truth = Lattice(100);
  CombMap map;
  map.time_days = 10;
  const Eigen::Vector2d anchor_error(5.4 + 0.3, 0);  // beyond half the 5.4 mm spacing
  for (int i = 0; i < 90; ++i) {
    combmap::Cell c;
    c.id = i;
    c.position_mm = truth[i].centre_mm + anchor_error;
    c.summary.predicted_class = truth[i].observation;
    c.last_observed_days = 9.5;
    map.cells.push_back(c);
  }
  // Without it the nearest true cells are the neighbours: the offset snaps to 0.3 mm and every
  // class (alternating along a row) is wrong.
  const auto blind = EvaluateMap(map, truth);
  CHECK(blind.map_offset_mm.x() == doctest::Approx(0.3));
  CHECK(blind.recent_accuracy() < 0.1);
  combmap::eval::MapMetricsOptions o;
  o.prior_offset_mm = anchor_error;
  const auto anchored = EvaluateMap(map, truth, o);
  CHECK(anchored.map_offset_mm.x() == doctest::Approx(5.7));
  CHECK(anchored.recent_accuracy() == doctest::Approx(1.0));
}

TEST_CASE("the map anchor file survives writing and reading; a malformed one is named with its line") {
  const auto dir = std::filesystem::temp_directory_path() / ("combmap_anchor_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / combmap::eval::kMapAnchorFileName;
  combmap::eval::WriteMapAnchorCsv(file, {-3.25, 7.5});
  const Eigen::Vector2d back = combmap::eval::ReadMapAnchorCsv(file);
  CHECK(back.x() == doctest::Approx(-3.25));
  CHECK(back.y() == doctest::Approx(7.5));
  std::ofstream(file) << "anchor_error_x_mm,anchor_error_y_mm\n1.5;2\n";
  CHECK_THROWS_WITH(combmap::eval::ReadMapAnchorCsv(file), doctest::Contains((file.string() + ":2: expected 'x_mm,y_mm'").c_str()));
  std::ofstream(file) << "anchor_error_x_mm,anchor_error_y_mm\n1.5,2mm\n";  // the whole field must be the number
  CHECK_THROWS_WITH(combmap::eval::ReadMapAnchorCsv(file), doctest::Contains(":2: expected 'x_mm,y_mm'"));
  std::ofstream(file) << "anchor_error_x_mm,anchor_error_y_mm\n\"1.5\",\"-2\"\n";  // RFC 4180 quotes
  CHECK(combmap::eval::ReadMapAnchorCsv(file).y() == doctest::Approx(-2));
  std::ofstream(file) << "dx,dy\n1,2\n";
  CHECK_THROWS_WITH(combmap::eval::ReadMapAnchorCsv(file), doctest::Contains(":1: not a map anchor file"));
  CHECK_THROWS_WITH(combmap::eval::ReadMapAnchorCsv(dir / "missing.csv"), doctest::Contains("missing.csv"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("the truth file keeps which cells were ever seen open; a file from before capped cells reads as open") {
  const auto dir = std::filesystem::temp_directory_path() / ("combmap_truth_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "true_cells.csv";
  const auto truth = Lattice(20);
  combmap::eval::WriteTruthCsv(file, truth);
  const auto back = combmap::eval::ReadTruthCsv(file);
  REQUIRE(back.size() == truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    CHECK(back[i].ever_visible == truth[i].ever_visible);
    CHECK(back[i].ever_visible_open == truth[i].ever_visible_open);
    CHECK(back[i].observation == truth[i].observation);
  }
  std::ofstream(file) << "cell_id,x_mm,y_mm,class,ever_visible,in_view_now\n7,1.0,2.0,honey,1,1\n";
  const auto old = combmap::eval::ReadTruthCsv(file);
  REQUIRE(old.size() == 1);
  CHECK(old[0].ever_visible_open);
  CHECK(old[0].in_view_now);
  std::ofstream(file) << "cell_id,x_mm,y_mm,class,ever_visible,ever_visible_open,in_view_now\n7,1.0,2.0,honey,1,1\n";
  CHECK_THROWS_WITH(combmap::eval::ReadTruthCsv(file), doctest::Contains(":2: expected 7 fields, got 6"));
  // Fields as RFC 4180 writes them (csv::SplitRecord): quotes removed; an unclosed one is named.
  std::ofstream(file) << "cell_id,x_mm,y_mm,class,ever_visible,ever_visible_open,in_view_now\n7,\"1.0\",2.0,\"honey\",1,0,1\n";
  const auto quoted = combmap::eval::ReadTruthCsv(file);
  REQUIRE(quoted.size() == 1);
  CHECK(quoted[0].observation == ObservationClass::kHoney);
  CHECK_FALSE(quoted[0].ever_visible_open);
  std::ofstream(file) << "cell_id,x_mm,y_mm,class,ever_visible,ever_visible_open,in_view_now\n7,1.0,2.0,\"honey,1,0,1\n";
  CHECK_THROWS_WITH(combmap::eval::ReadTruthCsv(file), doctest::Contains(":2: a quoted field is not closed"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("each predicted cell is listed with its truth, the belief's answer and its last observation, and written per scan") {
  const auto truth = Lattice(20);
  CombMap map;
  map.time_days = 10;
  for (int i = 0; i < 4; ++i) {
    combmap::Cell c;
    c.id = 50 + i;
    c.position_mm = truth[i].centre_mm;
    // Cell 0 predicted wrong (a larva believed capped after 3 days unseen), 1 right, 2-3 recent.
    c.summary.predicted_class = i == 0 ? ObservationClass::kCappedBrood : truth[i].observation;
    c.class_probabilities[static_cast<int>(c.summary.predicted_class)] = 0.75;
    c.last_observed_class = ObservationClass::kLarva;
    c.last_observed_days = i < 2 ? 7 : 9.5;
    c.observations = 3 + i;
    map.cells.push_back(c);
  }
  const auto m = EvaluateMap(map, truth);
  REQUIRE(m.predicted.size() == 2);
  CHECK(m.predicted_correct == 1);
  const auto& wrong = m.predicted[0].map_cell_id == 50 ? m.predicted[0] : m.predicted[1];
  CHECK(wrong.true_cell_id == 0);
  CHECK(wrong.truly == ObservationClass::kLarva);
  CHECK(wrong.predicted == ObservationClass::kCappedBrood);
  CHECK(wrong.confidence == doctest::Approx(0.75));
  CHECK(wrong.last_observed == ObservationClass::kLarva);
  CHECK(wrong.last_observed_days == doctest::Approx(7));
  CHECK(wrong.observations == 3);

  const auto dir = std::filesystem::temp_directory_path() / ("combmap_predicted_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto file = dir / "predicted_cells.csv";
  auto later = m;
  later.time_days = 11;
  combmap::eval::WritePredictedCellsCsv(file, {m, later});
  std::ifstream in(file);
  std::string header, line;
  std::getline(in, header);
  CHECK(header.rfind("time_days,map_cell_id,true_cell_id,true_class,predicted_class", 0) == 0);
  int rows = 0, wrong_rows = 0;
  while (std::getline(in, line)) {
    ++rows;
    if (line.find(",50,0,larva,capped_brood,0.7500,larva,7.0000,") != std::string::npos) ++wrong_rows;
  }
  CHECK(rows == 4);        // two predicted cells in each of two scans
  CHECK(wrong_rows == 2);  // unseen 3 days at day 10, 4 at day 11
  std::filesystem::remove_all(dir);
}
