// Scoring detections on marked real images with cells under bees (issues 14, 15): a detection on a
// hidden cell counts against precision and as "on a bee"; the located figures count the lattice's
// geometry-only proposals against every mark; marks kept apart from their images are read from
// marked_cells.json with the images' folder named.
#include "combmap/eval/real_images.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

using combmap::Detection;
using combmap::eval::MarkedCell;
using combmap::eval::MarkedImage;

namespace {

Detection At(double x, double y, double score = 0.9) {
  Detection d;
  d.centre_px = {x, y};
  d.radius_px = 40;
  d.score = score;
  return d;
}

// Three open cells in view and two under a bee, 100 px apart (a hexagonal row pair).
MarkedImage Marks() {
  MarkedImage m;
  m.image_file = "tile.png";
  m.format = "marked_cells.json";
  m.scale_mm_per_px = 0.053;
  for (double x : {100.0, 200.0, 300.0}) m.cells.push_back(MarkedCell{{x, 100}, 40, false, false});
  for (double x : {150.0, 250.0}) m.cells.push_back(MarkedCell{{x, 186.6}, 40, false, true});
  return m;
}

struct TempDir {
  std::filesystem::path path;
  TempDir() : path(std::filesystem::temp_directory_path() / ("combmap_real_images_test_" + std::to_string(::getpid()))) {
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

}  // namespace

TEST_CASE("a detection on a cell under a bee is on a bee, not a hit; the lattice's proposals count as located") {
  const std::vector<Detection> detections = {
      At(102, 101), At(199, 99),  // two open cells in view
      At(151, 186),               // on the first hidden cell: the detector reports a cell it cannot see
      At(250, 231.6),             // 45 px from the second hidden cell: no mark within 0.3 spacing, nearest is hidden
      At(600, 600),               // far from every mark: outside the marked region
      At(300, 100, 0.2)};         // below the score threshold
  const std::vector<Detection> proposed = {At(250, 186.6), At(102, 101)};  // a hole filled; a detection's own site
  combmap::eval::RealImageMatch match, located;
  const auto s = combmap::eval::ScoreRealImage(Marks(), detections, {}, {}, &match, proposed, &located);
  CHECK(s.marked == 3);
  CHECK(s.marked_hidden == 2);
  CHECK(s.detections == 5);
  CHECK(s.matched == 2);
  CHECK(s.matched_hidden == 1);
  CHECK(s.false_positives == 1);
  CHECK(s.outside_region == 1);
  CHECK(s.on_bee == 2);
  CHECK(*s.precision() == doctest::Approx(2.0 / 4));
  CHECK(*s.recall_all() == doctest::Approx(2.0 / 3));
  CHECK(match.on_bee == std::vector<bool>{false, false, true, true, false, false});
  // Located: the detections and the one new proposal; the proposal takes the second hidden cell
  // (distance 0), so the detection 45 px off it stays a false one.
  CHECK(s.located == 5);
  CHECK(s.located_matched == 4);
  CHECK(s.located_matched_hidden == 2);
  CHECK(s.located_false == 1);
  CHECK(*s.recall_located() == doctest::Approx(4.0 / 5));
  CHECK(*s.recall_hidden_located() == doctest::Approx(1.0));
  CHECK(*s.precision_located() == doctest::Approx(4.0 / 5));
  CHECK(located.detection_of_mark[4] == 6);  // the detections (0-5), then the new proposal
}

TEST_CASE("without hidden marks or proposals the scores are the bee-free ones") {
  MarkedImage m = Marks();
  m.cells.resize(3);
  const auto s = combmap::eval::ScoreRealImage(m, {At(100, 100), At(200, 100), At(150, 140)}, {}, {});  // the third between cells
  CHECK(s.marked_hidden == 0);
  CHECK(s.on_bee == 0);
  CHECK(s.false_positives == 1);
  CHECK(*s.precision() == doctest::Approx(2.0 / 3));
  CHECK(*s.precision_located() == doctest::Approx(2.0 / 3));
  CHECK(*s.recall_located() == doctest::Approx(2.0 / 3));
  CHECK(!s.recall_hidden_located());
}

// A cell is marked where its centre lies in the image, so a detection centred beyond the image is
// on no marked cell: not scored (outside the marked region), though a mark is within 0.75
// spacing; one beyond it that still matches a mark within 0.3 spacing is that mark.
TEST_CASE("a detection centred beyond the image is outside the marked region, unless it matches a mark") {
  MarkedImage m = Marks();
  m.cells.resize(3);
  m.cells.push_back(MarkedCell{{200, 20}, 40, false, false});  // a cell in the image's top row: spacing 90 px (median)
  const std::vector<Detection> detections = {At(100, 100), At(200, -25)};  // the second 45 px above the top row's mark
  const auto unknown_size = combmap::eval::ScoreRealImage(m, detections, {}, {});
  CHECK(unknown_size.false_positives == 1);  // no image size: as before
  m.image_size = cv::Size(400, 300);
  combmap::eval::RealImageMatch match;
  const auto s = combmap::eval::ScoreRealImage(m, detections, {}, {}, &match);
  CHECK(s.matched == 1);
  CHECK(s.false_positives == 0);
  CHECK(s.outside_region == 1);
  CHECK(match.outside == std::vector<bool>{false, true});
  CHECK(*s.precision_located() == doctest::Approx(1.0));
  const auto just_beyond = combmap::eval::ScoreRealImage(m, {At(200, -5)}, {}, {});  // 25 px from the mark
  CHECK(just_beyond.matched == 1);
  CHECK(just_beyond.outside_region == 0);
}

TEST_CASE("marks kept apart from their images: read from marked_cells.json, images from the folder named") {
  TempDir dir;
  const auto marks = dir.path / "marks", images = dir.path / "images";
  std::filesystem::create_directories(marks);
  std::filesystem::create_directories(images);
  std::ofstream(marks / "marked_cells.json") << R"({"images": [{"id": 7, "file_name": "tile.png", "scale_um_per_px": 35}],
    "annotations": [{"image_id": 7, "bbox": [60, 60, 80, 80], "category_id": 1},
                    {"image_id": 7, "bbox": [160, 60, 80, 80], "category_id": 2},
                    {"image_id": 7, "bbox": [110, 146, 80, 80], "category_id": 3}],
    "categories": [{"id": 1, "name": "open_cell"}, {"id": 2, "name": "capped_cell"}, {"id": 3, "name": "cell_under_bee"}]})";
  SUBCASE("the images are there") {
    cv::imwrite((images / "tile.png").string(), cv::Mat(300, 300, CV_8UC1, cv::Scalar(128)));
    const auto read = combmap::eval::ReadMarkedFolder(marks, images);
    REQUIRE(read.size() == 1);
    CHECK(read[0].image_file == images / "tile.png");
    CHECK(read[0].scale_mm_per_px == doctest::Approx(0.035));
    REQUIRE(read[0].cells.size() == 3);
    CHECK(!read[0].cells[0].capped);
    CHECK(read[0].cells[1].capped);
    CHECK(read[0].cells[2].hidden);
    CHECK(read[0].cells[2].centre_px.x() == doctest::Approx(150));
  }
  SUBCASE("an image is missing: the error names it and the folder") {
    try {
      combmap::eval::ReadMarkedFolder(marks, images);
      FAIL("no error");
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      CHECK(what.find("'tile.png' not found") != std::string::npos);
      CHECK(what.find(images.string()) != std::string::npos);
    }
  }
  SUBCASE("the images' folder is absent: the error names it") {
    try {
      combmap::eval::ReadMarkedFolder(marks, dir.path / "nowhere");
      FAIL("no error");
    } catch (const std::runtime_error& e) {
      CHECK(std::string(e.what()).find("images folder '" + (dir.path / "nowhere").string() + "' not found") != std::string::npos);
    }
  }
  SUBCASE("a category beyond unclear_cell is refused, naming the file") {
    std::ofstream(marks / "marked_cells.json") << R"({"images": [{"id": 1, "file_name": "tile.png"}],
      "annotations": [{"image_id": 1, "bbox": [0, 0, 9, 9], "category_id": 5}], "categories": []})";
    cv::imwrite((images / "tile.png").string(), cv::Mat(30, 30, CV_8UC1, cv::Scalar(128)));
    CHECK_THROWS_WITH_AS(combmap::eval::ReadMarkedFolder(marks, images),
                         doctest::Contains("marked_cells.json: category_id 5 (1 = open_cell, 2 = capped_cell, 3 = cell_under_bee, "
                                           "4 = unclear_cell)"),
                         std::runtime_error);
  }
}

TEST_CASE("an unclear mark is a cell for detection, but out of the open and capped figures and the classifier's agreement") {
  TempDir dir;
  const auto marks = dir.path / "marks", images = dir.path / "images";
  std::filesystem::create_directories(marks);
  std::filesystem::create_directories(images);
  cv::imwrite((images / "tile.png").string(), cv::Mat(300, 500, CV_8UC1, cv::Scalar(128)));
  // A row of four cells 100 px apart: open, capped, unclear, unclear.
  std::ofstream(marks / "marked_cells.json") << R"({"images": [{"id": 1, "file_name": "tile.png", "scale_um_per_px": 53}],
    "annotations": [{"image_id": 1, "bbox": [60, 60, 80, 80], "category_id": 1},
                    {"image_id": 1, "bbox": [160, 60, 80, 80], "category_id": 2},
                    {"image_id": 1, "bbox": [260, 60, 80, 80], "category_id": 4},
                    {"image_id": 1, "bbox": [360, 60, 80, 80], "category_id": 4}],
    "categories": [{"id": 1, "name": "open_cell"}, {"id": 2, "name": "capped_cell"}, {"id": 4, "name": "unclear_cell"}]})";
  const auto read = combmap::eval::ReadMarkedFolder(marks, images);
  REQUIRE(read.size() == 1);
  REQUIRE(read[0].cells.size() == 4);
  CHECK(read[0].cells[2].unclear);
  CHECK(!read[0].cells[2].hidden);
  CHECK(!read[0].cells[1].unclear);
  // Detections on the open, the capped and the first unclear cell; one between the unclear ones.
  // The classifier calls the open cell open, the capped cell capped, the unclear cell capped.
  const auto s = combmap::eval::ScoreRealImage(read[0], {At(100, 100), At(200, 100), At(300, 100), At(350, 140)},
                                               {false, true, true, false}, {});
  CHECK(s.marked == 4);  // cells in view, the unclear ones included
  CHECK(s.marked_open == 1);
  CHECK(s.marked_capped == 1);
  CHECK(s.marked_unclear == 2);
  CHECK(s.matched == 3);
  CHECK(s.matched_unclear == 1);
  CHECK(s.false_positives == 1);
  CHECK(*s.precision() == doctest::Approx(3.0 / 4));
  CHECK(*s.recall_all() == doctest::Approx(3.0 / 4));  // the undetected unclear cell is a miss
  CHECK(*s.recall_open() == doctest::Approx(1.0));
  CHECK(*s.recall_capped() == doctest::Approx(1.0));
  CHECK(s.classified_capped == 1);
  CHECK(s.classified_open == 1);
  CHECK(*s.capped_agreement() == doctest::Approx(1.0));  // the unclear cell called capped neither helps nor hurts
  CHECK(*s.open_agreement() == doctest::Approx(1.0));
  CHECK(s.classified_unclear == 1);
  CHECK(s.unclear_called_capped == 1);
  const std::string table = combmap::eval::FormatRealScores({s});
  CHECK(table.find("tile.png: 2 unclear marks") != std::string::npos);
  CHECK(table.find("1 detected, the classifier calls 1 of them capped_brood or honey") != std::string::npos);
}
