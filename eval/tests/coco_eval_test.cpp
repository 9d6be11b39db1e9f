// pycocotools-compatible evaluation: hand-made cases for crowd boxes, area ranges and the detection
// cap, and a fixed set checked number by number against coco_reference.py (numpy).
#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "combmap/eval/coco_eval.hpp"

using namespace combmap::eval;
namespace fs = std::filesystem;

namespace {

double Stat(const CocoEvalResult& r, const std::string& name) {
  for (const auto& [n, v] : r.stats) if (n == name) return v;
  throw std::runtime_error("no stat " + name);
}

CocoGroundTruth OneImage(std::vector<GroundTruthBox> boxes) {
  CocoGroundTruth gt;
  gt.image_files = {{1, "a.png"}};
  gt.categories = {{1, "cell"}};
  gt.boxes = std::move(boxes);
  return gt;
}

// A portable generator (std:: distributions differ between standard libraries).
struct Lcg {
  std::uint64_t state;
  double Uniform() {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  }
  int Below(int n) { return static_cast<int>(Uniform() * n); }
};

// Six images, three categories (the third without ground truth), boxes of every area range, crowd
// boxes, `area` below the box's (as a segmentation's is), tied scores, duplicates, false positives,
// an image without detections, one without ground truth, and one with 150 detections.
void WriteFixedSet(const fs::path& gt_file, const fs::path& results_file) {
  Lcg rng{20260217};
  nlohmann::json images = nlohmann::json::array(), anns = nlohmann::json::array(), results = nlohmann::json::array();
  const std::vector<int> image_ids = {3, 7, 11, 12, 20, 31};
  int ann_id = 1;
  for (int img : image_ids) {
    images.push_back({{"id", img}, {"file_name", "tile_" + std::to_string(img) + ".png"}, {"width", 640}, {"height", 480}});
    if (img == 31) continue;
    const int cells = img == 12 ? 140 : 10 + rng.Below(10);
    for (int c = 0; c < cells; ++c) {
      const int category = rng.Uniform() < 0.75 ? 1 : 2;
      const double size = img == 12 ? 12 + rng.Below(10) : 6 + rng.Below(135);
      const double w = size, h = size * (0.8 + 0.4 * rng.Uniform());
      const double x = rng.Below(600), y = rng.Below(440);
      const bool crowd = rng.Below(9) == 0;
      anns.push_back({{"id", ann_id++}, {"image_id", img}, {"category_id", category}, {"bbox", {x, y, w, h}},
                      {"area", w * h * (0.7 + 0.3 * rng.Uniform())}, {"iscrowd", crowd ? 1 : 0}});
      if (img == 20) continue;
      for (int copy = 0; copy < (rng.Uniform() < 0.15 ? 2 : 1); ++copy) {
        if (rng.Uniform() > 0.85) continue;
        const double dx = (rng.Uniform() - 0.5) * 0.5 * w, dy = (rng.Uniform() - 0.5) * 0.5 * h;
        const double score = std::round(100 * rng.Uniform()) / 100;  // ties
        results.push_back({{"image_id", img}, {"category_id", rng.Uniform() < 0.9 ? category : 3 - category},
                           {"bbox", {x + dx, y + dy, w * (0.85 + 0.3 * rng.Uniform()), h}}, {"score", score}});
      }
    }
    for (int fp = 0; fp < 4; ++fp) {
      results.push_back({{"image_id", img}, {"category_id", 1 + rng.Below(3)},
                         {"bbox", {rng.Below(600), rng.Below(440), 8 + rng.Below(100), 8 + rng.Below(100)}},
                         {"score", std::round(100 * rng.Uniform()) / 100}});
    }
  }
  results.push_back({{"image_id", 31}, {"category_id", 1}, {"bbox", {10, 10, 40, 40}}, {"score", 0.99}});
  const nlohmann::json gt = {{"images", images},
                             {"annotations", anns},
                             {"categories", {{{"id", 1}, {"name", "fully_visible"}},
                                             {{"id", 2}, {"name", "partially_occluded"}},
                                             {{"id", 3}, {"name", "unused"}}}}};
  std::ofstream(gt_file) << gt.dump();
  std::ofstream(results_file) << results.dump();
}

void CheckAgainstReference(const fs::path& dir, const std::vector<int>& max_dets) {
  const fs::path gt_file = dir / "gt.json", res_file = dir / "results.json", ref_file = dir / "reference.json";
  WriteFixedSet(gt_file, res_file);
  const std::string dets = std::to_string(max_dets[0]) + "," + std::to_string(max_dets[1]) + "," + std::to_string(max_dets[2]);
  const std::string cmd = std::string(COMBMAP_PYTHON) + " " + COMBMAP_EVAL_TEST_DIR + "/coco_reference.py " +
                          gt_file.string() + " " + res_file.string() + " " + dets + " " + ref_file.string();
  REQUIRE_MESSAGE(std::system(cmd.c_str()) == 0, "the numpy reference failed (needs Debian's python3-numpy): " << cmd);
  const auto ref = nlohmann::json::parse(std::ifstream(ref_file));

  const auto gt = ReadCocoGroundTruth(gt_file.string());
  const auto results = ReadCocoResults(res_file.string(), gt);
  const auto r = EvaluateCoco(gt, results, {.max_dets = max_dets});
  REQUIRE(r.precision.size() == ref["precision"].size());
  REQUIRE(r.recall.size() == ref["recall"].size());
  std::size_t differing = 0;
  for (std::size_t i = 0; i < r.precision.size(); ++i) differing += std::abs(r.precision[i] - ref["precision"][i].get<double>()) > 1e-12;
  for (std::size_t i = 0; i < r.recall.size(); ++i) differing += std::abs(r.recall[i] - ref["recall"][i].get<double>()) > 1e-12;
  CHECK(differing == 0);
  for (const auto& [name, value] : r.stats) {
    INFO(name);
    CHECK(value == doctest::Approx(ref["stats"][name].get<double>()).epsilon(1e-12));
  }
  REQUIRE(r.categories.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(r.categories[k].ap == doctest::Approx(ref["categories"][k]["AP"].get<double>()).epsilon(1e-12));
    CHECK(r.categories[k].ar == doctest::Approx(ref["categories"][k]["AR"].get<double>()).epsilon(1e-12));
  }
  CHECK(r.categories[2].ap == -1);  // no ground truth: absent, as in COCOeval
  // The set exercises what it is meant to: misses, false positives and the cap all matter.
  CHECK(Stat(r, "AP") > 0.05);
  CHECK(Stat(r, "AP") < 0.9);
  CHECK(Stat(r, "AP50") > Stat(r, "AP"));
  CHECK(Stat(r, "AR@1") < Stat(r, "AR@10"));
}

}  // namespace

TEST_CASE("numpy.linspace thresholds: 0.07 and 0.35 are i * step, not k / 100") {
  const auto& r = CocoRecallThresholds();
  REQUIRE(r.size() == 101);
  CHECK(r[35] == 35 * 0.01);
  CHECK(r[35] != 0.35);
  CHECK(r[100] == 1.0);
  CHECK(CocoIouThresholds()[8] == 8 * ((0.95 - 0.5) / 9) + 0.5);
  CHECK(CocoIouThresholds()[5] == 0.75);
}

TEST_CASE("COCO mode: a detection on a crowd box is neither a hit nor a false positive") {
  const auto gt = OneImage({{1, 1, cv::Rect2d(0, 0, 10, 10)}, {1, 1, cv::Rect2d(100, 100, 50, 50), -1, true}});
  const std::vector<DetectedBox> dets = {{1, 1, cv::Rect2d(110, 110, 10, 10), 0.95}, {1, 1, cv::Rect2d(0, 0, 10, 10), 0.9}};
  const auto r = EvaluateCoco(gt, dets);
  CHECK(Stat(r, "AP") == doctest::Approx(1.0));
  // The thesis's metrics count the crowd box as a cell and the detection in it as a miss.
  CHECK(*EvaluateDetections(gt.boxes, dets, gt.categories)[0].ap50 < 1.0);
}

TEST_CASE("COCO mode: area ranges use the annotation's area; max_dets caps each image") {
  // Two cells of box 40 x 40 whose `area` puts one in "small" (< 32^2) and one in "medium".
  const auto gt = OneImage({{1, 1, cv::Rect2d(0, 0, 40, 40), 900}, {1, 1, cv::Rect2d(100, 0, 40, 40), 1600},
                            {1, 1, cv::Rect2d(200, 0, 40, 40), 1600}});
  const std::vector<DetectedBox> dets = {{1, 1, cv::Rect2d(0, 0, 40, 40), 0.9}, {1, 1, cv::Rect2d(100, 0, 40, 40), 0.8},
                                         {1, 1, cv::Rect2d(200, 0, 40, 40), 0.7}};
  const auto r = EvaluateCoco(gt, dets, {.max_dets = {1, 2, 3}});
  CHECK(Stat(r, "AR@1") == doctest::Approx(1.0 / 3));
  CHECK(Stat(r, "AR@2") == doctest::Approx(2.0 / 3));
  CHECK(Stat(r, "AR@3") == doctest::Approx(1.0));
  CHECK(Stat(r, "AR_small") == doctest::Approx(1.0));
  CHECK(Stat(r, "AR_large") == -1);  // no ground truth that large
  CHECK_THROWS_WITH(EvaluateCoco(gt, dets, {.max_dets = {10, 5, 100}}), doctest::Contains("max_dets[1] = 5"));
}

TEST_CASE("COCO mode matches an independent numpy re-implementation of COCOeval on a fixed set") {
  const fs::path dir = fs::temp_directory_path() / ("combmap_coco_reference_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  SUBCASE("maxDets 1, 10, 100 (pycocotools' default)") { CheckAgainstReference(dir, {1, 10, 100}); }
  SUBCASE("maxDets 1, 10, 1000 (a comb tile has hundreds of cells)") { CheckAgainstReference(dir, {1, 10, 1000}); }
  fs::remove_all(dir);
}
