// `combmap eval real` as a user runs it, on a marked image the test draws itself (issue 15).
#include <doctest/doctest.h>

#include <fmt/format.h>

#include <fstream>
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
