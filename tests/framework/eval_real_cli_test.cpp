// `combmap eval real` as a user runs it, on a marked image the test draws itself (issue 15).
#include <doctest/doctest.h>

#include <fmt/format.h>

#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "test_util.hpp"

using combmap::test::RunCli;

namespace {

// A bee-free comb at 66 um/px (80 px between centres = 5.3 mm): open cells dark discs of 2.4 mm
// radius, capped cells flat wax like the walls (no edge a circle detector could follow); every
// cell marked in the biorobotics format. Returns the numbers of open and capped cells.
std::pair<int, int> WriteMarkedComb(const std::filesystem::path& dir) {
  cv::Mat image(560, 800, CV_8UC1, cv::Scalar(170));
  std::string json = "[";
  int open = 0, capped = 0;
  for (int row = 0; row < 6; ++row) {
    for (int col = 0; col < 9; ++col) {
      const double x = 80 + 80 * col + (row % 2 ? 40 : 0), y = 60 + 69.28 * row;
      if (x > 760) continue;
      const bool is_capped = col >= 6;
      if (!is_capped) cv::circle(image, cv::Point(cvRound(x), cvRound(y)), 35, cv::Scalar(60), cv::FILLED, cv::LINE_AA);
      (is_capped ? capped : open)++;
      json += fmt::format("{}{{\"center_x\": {:.0f}, \"center_y\": {:.0f}, \"radius\": 35, \"label\": \"unlabeled\"}}",
                          json.size() > 1 ? ", " : "", x, y);
    }
  }
  cv::imwrite((dir / "comb.png").string(), image);
  std::ofstream(dir / "comb.json") << json << "]\n";
  return {open, capped};
}

}  // namespace

TEST_CASE("combmap eval real scores a detector on a marked image with a known answer") {
  combmap::testing::TempDir dir;
  const auto images = dir.path() / "images";
  std::filesystem::create_directories(images);
  const auto [open, capped] = WriteMarkedComb(images);
  const auto out = dir.path() / "out";
  const auto r = RunCli(fmt::format("eval real {} --detector cht --no-classifier --out {}", images.string(), out.string()));
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  // The circle detector finds every dark open cell and no flat capped one, and nothing else.
  std::ifstream csv(out / "real_metrics.csv");
  std::string header, line;
  std::getline(csv, header);
  std::getline(csv, line);
  std::vector<std::string> f;
  std::stringstream ss(line);
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  f.resize(16);  // the classifier columns are empty (--no-classifier)
  CHECK(f[0] == "comb.png");
  CHECK(f[1] == "biorobotics");
  CHECK(std::stod(f[2]) == doctest::Approx(66.25).epsilon(0.01));  // measured from the marked lattice
  CHECK(std::stoi(f[4]) == open);    // open vs capped from the interior grey
  CHECK(std::stoi(f[5]) == capped);
  CHECK(std::stod(f[10]) == doctest::Approx(1.0));                                  // precision
  CHECK(std::stod(f[11]) == doctest::Approx(static_cast<double>(open) / (open + capped)).epsilon(1e-3));  // recall of all cells
  CHECK(std::stod(f[12]) == doctest::Approx(1.0));                                  // recall of open cells
  CHECK(std::stod(f[13]) == doctest::Approx(0.0));                                  // recall of capped cells
  CHECK(std::filesystem::file_size(out / "comb_real_eval.png") > 1000);
  CHECK(r.output.find("all images (pooled)") != std::string::npos);
}

TEST_CASE("combmap eval real refuses an image without its marked-cells file, naming it and what was looked for") {
  combmap::testing::TempDir dir;
  WriteMarkedComb(dir.path());
  cv::imwrite((dir.path() / "unmarked.png").string(), cv::Mat(64, 64, CV_8UC1, cv::Scalar(128)));
  const auto r = RunCli(fmt::format("eval real {} --detector cht --no-classifier --out {}", dir.path().string(),
                                    (dir.path() / "out").string()));
  CHECK(r.exit_code != 0);
  CHECK(r.output.find("unmarked.png: no marked cells for this image") != std::string::npos);
  CHECK(r.output.find("unmarked.json") != std::string::npos);
  CHECK(r.output.find("unmarked_annotations.txt") != std::string::npos);
  CHECK(!std::filesystem::exists(dir.path() / "out" / "real_metrics.csv"));  // nothing scored
}

namespace {

// The comb of WriteMarkedComb, every cell a dark open disc, drawn on `image`; the marks' COCO-like
// annotations (image 1), each cell's category_id from `category(row, col)`, counted in `counts`.
std::string DrawOpenComb(cv::Mat* image, const std::function<int(int, int)>& category, std::map<int, int>* counts) {
  std::string annotations;
  for (int row = 0; row < 6; ++row) {
    for (int col = 0; col < 9; ++col) {
      const double x = 80 + 80 * col + (row % 2 ? 40 : 0), y = 60 + 69.28 * row;
      if (x > 760) continue;
      const int id = category(row, col);
      cv::circle(*image, cv::Point(cvRound(x), cvRound(y)), 35, cv::Scalar(60), cv::FILLED, cv::LINE_AA);
      ++(*counts)[id];
      annotations += fmt::format("{}{{\"image_id\": 1, \"bbox\": [{:.1f}, {:.1f}, 70, 70], \"category_id\": {}}}",
                                 annotations.empty() ? "" : ", ", x - 35, y - 35, id);
    }
  }
  return annotations;
}

// The comb of WriteMarkedComb, all open, with a striped bee-sized block over two neighbouring cells
// of the third row; marks in marked_cells.json under `marks` (category 3 for the two cells under the
// "bee"), the image in `images`. Returns the numbers of cells in view and hidden. (A plain ellipse
// will not do: its rounded ends are circles a circle detector finds, just where the hidden cells
// are. Neither will a flat block whose edges lie where the cells' walls would: lattice.complete
// takes those edges for walls and calls the cells seen.)
std::pair<int, int> WriteCombWithBee(const std::filesystem::path& marks, const std::filesystem::path& images) {
  cv::Mat image(560, 800, CV_8UC1, cv::Scalar(170));
  std::map<int, int> counts;
  const std::string annotations =
      DrawOpenComb(&image, [](int row, int col) { return row == 2 && (col == 3 || col == 4) ? 3 : 1; }, &counts);
  for (int x = 360 - 82; x < 360 + 82; ++x)  // 7 px stripes across 164 x 90 px: the hidden cells and their walls
    image(cv::Rect(x, 199 - 45, 1, 90)).setTo(cv::Scalar((x / 7) % 2 == 0 ? 235 : 130));
  cv::imwrite((images / "bee_tile.png").string(), image);
  std::ofstream(marks / "marked_cells.json")
      << "{\"images\": [{\"id\": 1, \"file_name\": \"bee_tile.png\", \"width\": 800, \"height\": 560}],\n \"annotations\": ["
      << annotations << "],\n \"categories\": [{\"id\": 1, \"name\": \"open_cell\"}, {\"id\": 2, \"name\": \"capped_cell\"}, "
      << "{\"id\": 3, \"name\": \"cell_under_bee\"}]}\n";
  return {counts[1], counts[3]};
}

std::map<std::string, std::string> CsvRow(const std::filesystem::path& csv_file) {
  std::ifstream csv(csv_file);
  std::string header, line;
  std::getline(csv, header);
  std::getline(csv, line);
  std::vector<std::string> names, values;
  std::stringstream hs(header), ls(line);
  for (std::string x; std::getline(hs, x, ',');) names.push_back(x);
  for (std::string x; std::getline(ls, x, ',');) values.push_back(x);
  values.resize(names.size());
  std::map<std::string, std::string> row;
  for (std::size_t i = 0; i < names.size(); ++i) row[names[i]] = values[i];
  return row;
}

}  // namespace

TEST_CASE("combmap eval real with marks apart from the image: cells under a bee are located by the lattice, not detected") {
  combmap::testing::TempDir dir;
  const auto marks = dir.path() / "marks", images = dir.path() / "images";
  std::filesystem::create_directories(marks);
  std::filesystem::create_directories(images);
  const auto [seen, hidden] = WriteCombWithBee(marks, images);
  for (const bool lattice : {false, true}) {
    CAPTURE(lattice);
    const auto out = dir.path() / (lattice ? "lattice" : "plain");
    const auto r = RunCli(fmt::format("eval real {} --images {} --detector cht --no-classifier {} --out {}", marks.string(),
                                      images.string(), lattice ? "--lattice" : "", out.string()));
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    auto row = CsvRow(out / "real_metrics.csv");
    CHECK(row["image"] == "bee_tile.png");
    CHECK(std::stoi(row["marked"]) == seen);
    CHECK(std::stoi(row["marked_hidden"]) == hidden);
    CHECK(std::stod(row["precision"]) == doctest::Approx(1.0));
    CHECK(std::stod(row["recall_open"]) == doctest::Approx(1.0));
    CHECK(std::stoi(row["on_bee"]) == 0);  // nothing detected on the bright "bee"
    // Without the lattice only the cells in view are located; with it the two under the bee too.
    CHECK(std::stoi(row["located_matched_hidden"]) == (lattice ? hidden : 0));
    CHECK(std::stod(row["recall_located"]) == doctest::Approx(double(seen + (lattice ? hidden : 0)) / (seen + hidden)).epsilon(1e-3));
    CHECK(std::stod(row["precision_located"]) == doctest::Approx(1.0));
    CHECK(std::filesystem::file_size(out / "bee_tile_real_eval.png") > 1000);
  }
}

TEST_CASE("combmap eval real --images names the images' folder when it is absent") {
  combmap::testing::TempDir dir;
  const auto marks = dir.path() / "marks";
  std::filesystem::create_directories(marks);
  std::filesystem::create_directories(dir.path() / "images");
  WriteCombWithBee(marks, dir.path() / "images");
  const auto absent = dir.path() / "shared-data-not-here";
  const auto r = RunCli(fmt::format("eval real {} --images {} --detector cht --no-classifier --out {}", marks.string(), absent.string(),
                                    (dir.path() / "out").string()));
  CHECK(r.exit_code != 0);
  CHECK(r.output.find("images folder '" + absent.string() + "' not found") != std::string::npos);
}

TEST_CASE("combmap eval real --marks-as-detections scores the classifier on every marked cell, no detector run") {
  combmap::testing::TempDir dir;
  const auto images = dir.path() / "images";
  std::filesystem::create_directories(images);
  const auto [open, capped] = WriteMarkedComb(images);
  const auto out = dir.path() / "out";
  const auto r = RunCli(fmt::format("eval real {} --marks-as-detections --out {}", images.string(), out.string()));
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto row = CsvRow(out / "real_metrics.csv");
  CHECK(std::stoi(row.at("detections")) == open + capped);  // one detection per mark
  CHECK(std::stod(row.at("precision")) == doctest::Approx(1.0));  // each on its mark
  CHECK(std::stod(row.at("recall_all")) == doctest::Approx(1.0));
  CHECK(std::stod(row.at("capped_called_capped")) >= 0);  // both classifier columns measured
  CHECK(std::stod(row.at("open_called_open")) >= 0);
  CHECK(r.output.find("the marks as detections") != std::string::npos);

  const auto bad = RunCli(fmt::format("eval real {} --marks-as-detections --lattice --out {}", images.string(), out.string()));
  CHECK(bad.exit_code != 0);
  CHECK(bad.output.find("--marks-as-detections: no --lattice") != std::string::npos);
}

TEST_CASE("combmap eval real: unclear marks count for detection, not for open or capped") {
  // The comb of WriteMarkedComb, all open (dark discs), with the first row's cells marked unclear
  // (category 4): the circle detector finds them all; recall of open cells is over the open marks only.
  combmap::testing::TempDir dir;
  const auto marks = dir.path() / "marks", images = dir.path() / "images";
  std::filesystem::create_directories(marks);
  std::filesystem::create_directories(images);
  cv::Mat image(560, 800, CV_8UC1, cv::Scalar(170));
  std::map<int, int> counts;
  const std::string annotations = DrawOpenComb(&image, [](int row, int) { return row == 0 ? 4 : 1; }, &counts);
  const int open = counts[1], unclear = counts[4];
  cv::imwrite((images / "comb.png").string(), image);
  std::ofstream(marks / "marked_cells.json") << "{\"images\": [{\"id\": 1, \"file_name\": \"comb.png\"}], \"annotations\": ["
                                             << annotations << "], \"categories\": []}\n";
  const auto out = dir.path() / "out";
  const auto r = RunCli(fmt::format("eval real {} --images {} --detector cht --no-classifier --out {}", marks.string(), images.string(),
                                    out.string()));
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto row = CsvRow(out / "real_metrics.csv");
  CHECK(std::stoi(row.at("marked")) == open + unclear);
  CHECK(std::stoi(row.at("marked_open")) == open);
  CHECK(std::stoi(row.at("marked_capped")) == 0);
  CHECK(std::stoi(row.at("marked_unclear")) == unclear);
  CHECK(std::stoi(row.at("matched_unclear")) == unclear);
  CHECK(std::stod(row.at("precision")) == doctest::Approx(1.0));  // a detection on an unclear mark is a hit
  CHECK(std::stod(row.at("recall_all")) == doctest::Approx(1.0));
  CHECK(std::stod(row.at("recall_open")) == doctest::Approx(1.0));
  CHECK(row.at("recall_capped").empty());  // no capped mark
  CHECK(r.output.find(fmt::format("comb.png: {} unclear marks", unclear)) != std::string::npos);
}
