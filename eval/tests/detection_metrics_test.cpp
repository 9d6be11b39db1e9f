// Detection metrics on hand-made cases with known answers.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>

#include "combmap/eval/detection_metrics.hpp"

using namespace combmap::eval;

namespace {
GroundTruthBox G(std::int64_t img, double x, double y, int cat = 1) { return {img, cat, cv::Rect2d(x, y, 10, 10)}; }
DetectedBox D(std::int64_t img, double x, double y, double score, int cat = 1) {
  return {img, cat, cv::Rect2d(x, y, 10, 10), score};
}
}  // namespace

TEST_CASE("perfect detections give AP 1 at every threshold, P = R = 1") {
  const std::vector<GroundTruthBox> gt = {G(1, 0, 0), G(1, 20, 0), G(2, 0, 0)};
  const std::vector<DetectedBox> dets = {D(1, 0, 0, 0.9), D(1, 20, 0, 0.8), D(2, 0, 0, 0.7)};
  const auto m = EvaluateDetections(gt, dets, {{1, "cell"}});
  REQUIRE(m.size() == 1);
  CHECK(*m[0].ap == doctest::Approx(1.0));
  CHECK(*m[0].ap50 == doctest::Approx(1.0));
  CHECK(m[0].precision == 1.0);
  CHECK(m[0].recall == 1.0);
}

TEST_CASE("half the ground truth found, no false positives: AP50 = 51/101") {
  // Recall reaches 0.5 with precision 1; the 101-point sum counts recall 0.00..0.50 (51 points).
  const std::vector<GroundTruthBox> gt = {G(1, 0, 0), G(1, 20, 0)};
  const std::vector<DetectedBox> dets = {D(1, 0, 0, 0.9)};
  CHECK(AveragePrecision(gt, dets, 0.5) == doctest::Approx(51.0 / 101.0));
}

TEST_CASE("a false positive ranked first halves the precision at every recall") {
  const std::vector<GroundTruthBox> gt = {G(1, 0, 0)};
  const std::vector<DetectedBox> dets = {D(1, 50, 50, 0.9), D(1, 0, 0, 0.8)};
  CHECK(AveragePrecision(gt, dets, 0.5) == doctest::Approx(0.5));
  // Ranked last, it costs nothing.
  const std::vector<DetectedBox> later = {D(1, 0, 0, 0.9), D(1, 50, 50, 0.8)};
  CHECK(AveragePrecision(gt, later, 0.5) == doctest::Approx(1.0));
}

TEST_CASE("a shifted box counts at loose IoU thresholds only") {
  // Shift by 2 px of 10: IoU = 80/120 = 0.667, a hit for thresholds 0.50..0.65 (4 of 10).
  const std::vector<GroundTruthBox> gt = {G(1, 0, 0)};
  const std::vector<DetectedBox> dets = {D(1, 2, 0, 0.9)};
  const auto m = EvaluateDetections(gt, dets, {{1, "cell"}});
  CHECK(*m[0].ap50 == doctest::Approx(1.0));
  CHECK(*m[0].ap == doctest::Approx(0.4));
}

TEST_CASE("two detections of one cell: the second is a false positive") {
  const std::vector<GroundTruthBox> gt = {G(1, 0, 0)};
  const std::vector<DetectedBox> dets = {D(1, 0, 0, 0.9), D(1, 1, 0, 0.8)};
  const auto m = EvaluateDetections(gt, dets, {{1, "cell"}});
  CHECK(m[0].true_positives == 1);
  CHECK(m[0].false_positives == 1);
  CHECK(m[0].precision == doctest::Approx(0.5));
}

TEST_CASE("precision and recall count only detections scoring at least 0.5, per class") {
  const std::vector<GroundTruthBox> gt = {G(1, 0, 0, 1), G(1, 20, 0, 1), G(1, 40, 0, 2)};
  const std::vector<DetectedBox> dets = {D(1, 0, 0, 0.9, 1), D(1, 20, 0, 0.3, 1), D(1, 40, 0, 0.6, 1)};
  const auto m = EvaluateDetections(gt, dets, {{1, "fully_visible"}, {2, "partially_occluded"}});
  CHECK(m[0].recall == doctest::Approx(0.5));          // the 0.3 detection is below the threshold
  CHECK(m[0].precision == doctest::Approx(0.5));       // the 0.6 one is in the wrong class
  CHECK(m[1].recall == 0.0);
  CHECK(m[1].detections == 0);
  const auto agnostic = EvaluateDetections(gt, dets, {{1, "a"}, {2, "b"}}, {.class_agnostic = true});
  CHECK(agnostic[0].recall == doctest::Approx(2.0 / 3.0));
  CHECK(agnostic[0].precision == doctest::Approx(1.0));
}

TEST_CASE("a class without ground truth has no AP") {
  const auto m = EvaluateDetections({}, {D(1, 0, 0, 0.9)}, {{1, "cell"}});
  CHECK_FALSE(m[0].ap.has_value());
  CHECK(m[0].false_positives == 1);
}

TEST_CASE("results name their image by file: exact path, or a unique last component, wins over image_id") {
  const auto dir = std::filesystem::temp_directory_path() / "combmap_coco_file_names";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "gt.json") << R"({"images": [{"id": 7, "file_name": "images/test/s0_t1.png", "width": 100, "height": 100},
                                                   {"id": 9, "file_name": "images/test/s0_t2.png", "width": 100, "height": 100}],
    "annotations": [{"id": 1, "image_id": 9, "category_id": 1, "bbox": [10, 10, 20, 20], "area": 400, "iscrowd": 0}],
    "categories": [{"id": 1, "name": "fully_visible"}, {"id": 2, "name": "partially_occluded"}]})";
  // `combmap detect` numbers the images it was given (0) and writes the path it was given.
  std::ofstream(dir / "res.json") << R"([{"image_id": 0, "file_name": "/data/tiles/s0_t2.png", "category_id": 1, "bbox": [10, 10, 20, 20], "score": 0.9}])";
  const auto gt = combmap::eval::ReadCocoGroundTruth((dir / "gt.json").string());
  const auto res = combmap::eval::ReadCocoResults((dir / "res.json").string(), gt);
  REQUIRE(res.size() == 1);
  CHECK(res[0].image_id == 9);
  std::ofstream(dir / "bad.json") << R"([{"file_name": "s0_t5.png", "category_id": 1, "bbox": [1, 1, 2, 2], "score": 0.9}])";
  CHECK_THROWS_WITH(combmap::eval::ReadCocoResults((dir / "bad.json").string(), gt), doctest::Contains("'s0_t5.png' is not in the ground truth"));
  std::filesystem::remove_all(dir);
}
