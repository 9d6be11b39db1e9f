// `combmap dataset from-real`'s crops: open vs capped as eval real decides it, the classifier's own
// cut at the image's scale (and at the scale factors asked for), whole comb squares per split.
#include "combmap/eval/real_crops.hpp"

#include <doctest/doctest.h>
#include <fmt/format.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "combmap/imaging/cell_crop.hpp"
#include "combmap/testing/stage_runner.hpp"

namespace fs = std::filesystem;

namespace {

// 8 x 6 cells, 64 px apart (5.3 mm: 82.8 um/px); the right half capped (light), the left open (dark).
fs::path WriteComb(const fs::path& dir) {
  fs::create_directories(dir);
  cv::Mat image(420, 560, CV_8UC1, cv::Scalar(150));
  std::string json = "[";
  for (int row = 0; row < 6; ++row)
    for (int col = 0; col < 8; ++col) {
      const double x = 50 + 64 * col + (row % 2 ? 32 : 0), y = 45 + 55.43 * row;
      cv::circle(image, cv::Point(cvRound(x), cvRound(y)), 27, cv::Scalar(col >= 4 ? 200 : 50), cv::FILLED);
      json += fmt::format("{}{{\"center_x\": {}, \"center_y\": {}, \"radius\": 27, \"label\": \"unlabeled\"}}", json.size() > 1 ? ", " : "", x, y);
    }
  cv::imwrite((dir / "comb.png").string(), image);
  std::ofstream(dir / "comb.json") << json << "]\n";
  return dir / "comb.png";
}

std::vector<std::map<std::string, std::string>> ReadCsv(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ',');) header.push_back(h);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::map<std::string, std::string> row;
    std::string v;
    for (const auto& h : header) std::getline(ss, v, ','), row[h] = v;
    rows.push_back(row);
  }
  return rows;
}

}  // namespace

TEST_CASE("real crops: every mark labelled as eval real labels it, cut as the classifier cuts it, split by comb square") {
  combmap::testing::TempDir dir;
  const fs::path image = WriteComb(dir.path() / "images");
  combmap::eval::RealCropOptions o;
  o.scale_factors = {1.0, 1.2};
  o.split = {0.5, 0.5, 0};
  o.split_region_mm = 10;
  const auto summary = combmap::eval::WriteRealCrops({combmap::eval::ReadMarkedImage(image)}, dir.path() / "out", o);
  CHECK(summary.images == 1);
  CHECK(summary.crops == 2 * 48);
  CHECK(summary.capped[0] + summary.capped[1] == 24);
  CHECK(summary.open[0] + summary.open[1] == 24);
  CHECK(summary.capped[2] + summary.open[2] == 0);
  // Half the marks each way within one square's worth (10 mm squares hold ~4 cells).
  CHECK(std::abs(summary.capped[0] + summary.open[0] - 24) <= 6);

  const cv::Mat grey = cv::imread(image.string(), cv::IMREAD_GRAYSCALE);
  const double scale_mm = 5.3 / 64;  // the marked lattice's spacing
  std::map<std::pair<long, long>, std::set<std::string>> splits_of_square;
  int rows_seen = 0;
  for (const std::string split : {"train", "val"}) {
    for (const auto& r : ReadCsv(dir.path() / "out" / split / "labels.csv")) {
      ++rows_seen;
      const double x = std::stod(r.at("x_px")), y = std::stod(r.at("y_px")), f = std::stod(r.at("scale_factor"));
      CHECK(r.at("capped") == (x >= 50 + 64 * 4 ? "1" : "0"));
      CHECK(std::stod(r.at("scale_um_per_px")) == doctest::Approx(1000 * scale_mm).epsilon(1e-3));
      const cv::Mat want = combmap::imaging::CropSquare(grey, {x, y}, 10.6 / (scale_mm * f), 128);
      const cv::Mat got = cv::imread((dir.path() / "out" / r.at("file")).string(), cv::IMREAD_GRAYSCALE);
      REQUIRE(got.size() == want.size());
      CHECK(cv::norm(got, want, cv::NORM_INF) <= 1);  // the centre is written to 0.01 px
      splits_of_square[{std::lround(std::floor(x * scale_mm / 10)), std::lround(std::floor(y * scale_mm / 10))}].insert(split);
    }
  }
  CHECK(rows_seen == 96);
  for (const auto& [square, splits] : splits_of_square) CHECK(splits.size() == 1);
}

TEST_CASE("real crops: the split is the same for a seed and bad options are named") {
  combmap::testing::TempDir dir;
  const auto marks = combmap::eval::ReadMarkedImage(WriteComb(dir.path() / "images"));
  combmap::eval::RealCropOptions o;
  o.split_region_mm = 10;
  CHECK(combmap::eval::SplitMarksByRegion(marks, 0.083, o) == combmap::eval::SplitMarksByRegion(marks, 0.083, o));
  o.scale_factors = {3.0};
  CHECK_THROWS_WITH_AS(combmap::eval::SplitMarksByRegion(marks, 0.083, o), doctest::Contains("scale factor 3"), std::invalid_argument);
  o.scale_factors = {1.0};
  o.split = {0, 0, 0};
  CHECK_THROWS_WITH_AS(combmap::eval::WriteRealCrops({marks}, dir.path() / "out", o), doctest::Contains("split"), std::invalid_argument);
}

TEST_CASE("the marks as detections: one per mark, at its centre and radius") {
  combmap::testing::TempDir dir;
  const auto marks = combmap::eval::ReadMarkedImage(WriteComb(dir.path() / "images"));
  const auto d = combmap::eval::MarksAsDetections(marks);
  REQUIRE(d.size() == marks.cells.size());
  CHECK(d[3].centre_px == marks.cells[3].centre_px);
  CHECK(d[3].radius_px == doctest::Approx(27));
  CHECK(d[3].box_px.width == doctest::Approx(54));
}

TEST_CASE("real crops: a mark whose content is unclear gives no crop (no label to learn)") {
  combmap::testing::TempDir dir;
  auto marks = combmap::eval::ReadMarkedImage(WriteComb(dir.path() / "images"));
  for (int i : {0, 1, 2, 4, 5}) marks.cells[i].unclear = true;  // the first row: three open cells, two capped
  combmap::eval::RealCropOptions o;
  o.scale_factors = {1.0};
  o.split = {1, 0, 0};
  const auto summary = combmap::eval::WriteRealCrops({marks}, dir.path() / "out", o);
  CHECK(summary.crops == 48 - 5);
  CHECK(summary.open[0] == 24 - 3);
  CHECK(summary.capped[0] == 24 - 2);
  for (const auto& r : ReadCsv(dir.path() / "out" / "train" / "labels.csv")) CHECK(r.at("mark") != "4");
}
