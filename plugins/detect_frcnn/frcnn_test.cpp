// detect_frcnn: the C++ glue against torchvision (golden files made by
// training/frcnn/make_golden.py), its pieces on known answers, and bad input.
#define DOCTEST_CONFIG_IMPLEMENT_WITH_MAIN
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "combmap/sim/simulator.hpp"
#include "combmap/testing/conformance.hpp"
#include "combmap/testing/stage_runner.hpp"
#include "frcnn_detector.hpp"
#include "frcnn_model.hpp"

namespace fs = std::filesystem;
using namespace combmap::detect_frcnn;

namespace {
const fs::path kTestdata = fs::absolute("testdata");

nlohmann::json Golden() {
  std::ifstream in(kTestdata / "golden_expected.json");
  REQUIRE(in.good());
  return nlohmann::json::parse(in);
}

double BoxIoU(const BoxF& a, const BoxF& b) {
  const auto rect = [](const BoxF& f) { return cv::Rect2d(f.x1, f.y1, f.x2 - f.x1, f.y2 - f.y1); };
  return combmap::IoU(rect(a), rect(b));
}

BoxF FromJson(const nlohmann::json& j) { return {j[0].get<float>(), j[1].get<float>(), j[2].get<float>(), j[3].get<float>()}; }

// Each expected detection must have its own C++ detection of the same class with IoU > 0.99 and
// score within 1e-3 (matched greedily, best IoU first); the counts must be equal.
void CheckMatches(const std::vector<RawDetection>& got, const std::vector<RawDetection>& want) {
  REQUIRE(got.size() == want.size());
  std::vector<bool> used(got.size(), false);
  int matched = 0;
  for (const auto& w : want) {
    int best = -1;
    double best_iou = 0;
    for (std::size_t i = 0; i < got.size(); ++i) {
      if (used[i] || got[i].label != w.label) continue;
      const double iou = BoxIoU(got[i].box, w.box);
      if (iou > best_iou) best_iou = iou, best = static_cast<int>(i);
    }
    CAPTURE(w.box.x1);
    CAPTURE(w.box.y1);
    CAPTURE(w.score);
    REQUIRE(best >= 0);
    CHECK(best_iou > 0.99);
    CHECK(std::abs(got[best].score - w.score) < 1e-3);
    used[best] = true;
    ++matched;
  }
  CHECK(matched == static_cast<int>(want.size()));
}

std::vector<RawDetection> Expected(const nlohmann::json& golden) {
  std::vector<RawDetection> want;
  for (const auto& d : golden["detections"]) want.push_back({FromJson(d["box"]), d["label"].get<int>(), d["score"].get<float>()});
  return want;
}

combmap::Tile SimulatedTile(int tile_index) {
  combmap::sim::SimulatorOptions o;
  o.render.bee_coverage = 0.2;
  o.gantry.season_days = 1;
  o.render.image_width_px = 400;
  o.render.image_height_px = 300;
  combmap::sim::HiveSimulator sim(o);
  return sim.RenderTile(sim.PlanScans().front(), tile_index);
}

std::string GoldenParams() { return "{model: " + (kTestdata / "golden_frcnn.yaml").string() + "}"; }
}  // namespace

TEST_CASE("detect_frcnn reproduces torchvision's FasterRCNN.eval() on the golden image (IoU > 0.99, score within 1e-3)") {
  const auto golden = Golden();
  const FasterRcnn model(kTestdata / golden["settings"].get<std::string>());
  const cv::Mat image = cv::imread((kTestdata / golden["image"].get<std::string>()).string(), cv::IMREAD_GRAYSCALE);
  REQUIRE(!image.empty());
  const auto want = Expected(golden);
  REQUIRE(want.size() > 50);  // the golden case is not trivial
  CheckMatches(model.Detect(image), want);
}

TEST_CASE("detect_frcnn.onnx emits torchvision's detections after class-agnostic NMS at IoU 0.3") {
  const auto golden = Golden();
  const auto all = Expected(golden);
  std::vector<RawDetection> want;
  for (const auto& i : golden["after_agnostic_nms_0.3"]) want.push_back(all[i.get<int>()]);
  combmap::Tile tile;
  tile.image = cv::imread((kTestdata / golden["image"].get<std::string>()).string(), cv::IMREAD_GRAYSCALE);
  // min_score 0: the stage's extra threshold off, torchvision's box_score_thresh still applies;
  // working_scale_mm_per_px 0: torchvision's own resize, as the golden output was made.
  combmap::testing::StageRunner frcnn("detect_frcnn.onnx", "{model: " + (kTestdata / "golden_frcnn.yaml").string() +
                                                              ", min_score: 0, working_scale_mm_per_px: 0}");
  const auto out = frcnn.Process(tile.key(), {{"tile", combmap::Packet::Make(tile)}});
  const auto* dets = out.Get<combmap::Detections>("detections");
  REQUIRE(dets != nullptr);
  std::vector<RawDetection> got;
  for (const auto& d : dets->cells) {
    got.push_back({{static_cast<float>(d.box_px.x), static_cast<float>(d.box_px.y), static_cast<float>(d.box_px.br().x),
                    static_cast<float>(d.box_px.br().y)},
                   d.detection_class == combmap::DetectionClass::kFullyVisible ? 1 : 2,
                   d.score});
    CHECK(d.centre_px.x() == doctest::Approx(d.box_px.x + d.box_px.width / 2));
    CHECK(d.radius_px == doctest::Approx(std::max(d.box_px.width, d.box_px.height) / 2));
  }
  CheckMatches(got, want);
}

TEST_CASE("detect_frcnn resizes as torchvision: float32 scale, floor") {
  CHECK(ResizedSize({400, 300}, 240, 400) == cv::Size(320, 240));
  // 378 / 1080 = 0.35 is 0.34999999 in float32: torchvision makes 671 x 377 of a 1920 x 1080 tile.
  CHECK(ResizedSize({1920, 1080}, 378, 672) == cv::Size(671, 377));
  CHECK(ResizedSize({1920, 1080}, 800, 1333) == cv::Size(1333, 749));  // the long side binds
}

TEST_CASE("detect_frcnn anchors follow torchvision's AnchorGenerator order and rounding") {
  const auto a = LevelAnchors(32, {0.5, 1.0, 2.0}, 2, 3, 4, 4);
  REQUIRE(a.size() == 2 * 3 * 3);
  // ratio 0.5: w = 32 * sqrt(2) = 45.25 -> +-22.6 -> 23, h = 22.6 -> +-11.3 -> 11
  CHECK(a[0].x1 == -23);
  CHECK(a[0].y1 == -11);
  CHECK(a[1].x1 == -16);  // ratio 1
  CHECK(a[1].y2 == 16);
  CHECK(a[3].x1 == -23 + 4);  // next location along x, same ratio
  CHECK(a[9].y1 == -11 + 4);  // next row
}

TEST_CASE("detect_frcnn RoIAlign averages bilinear samples as torchvision (exact on a linear map)") {
  // f(c, y, x) = x + 10 y + 100 c: bilinear interpolation is exact, so each bin is the value at
  // its sample mean = its centre.
  const int shape[4] = {1, 2, 8, 10};
  cv::Mat f(4, shape, CV_32F);
  for (int c = 0; c < 2; ++c)
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 10; ++x) f.ptr<float>(0, c)[y * 10 + x] = static_cast<float>(x + 10 * y + 100 * c);
  const std::vector<BoxF> boxes{{8, 4, 24, 20}};  // image px; spatial_scale 0.5 -> [4, 2, 12, 10]
  std::vector<float> out(2 * 2 * 2);
  RoiAlign(f, boxes, {0}, 0.5f, 2, 2, out.data());
  // Bins of 4 x 4 feature px, 2 x 2 samples each: the first bin samples x 5, 7 and y 3, 5.
  CHECK(out[0] == doctest::Approx(6 + 10 * 4));
  CHECK(out[4] == doctest::Approx(6 + 10 * 4 + 100));
  // A sample beyond the map (x > width) contributes zero: a box far outside gives 0.
  const std::vector<BoxF> outside{{100, 100, 120, 120}};
  RoiAlign(f, outside, {0}, 0.5f, 2, 2, out.data());
  CHECK(out[0] == 0.0f);
}

TEST_CASE("detect_frcnn names what is wrong with a settings file or a graph") {
  combmap::testing::TempDir dir;
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir.path() / name) << text;
    return dir.path() / name;
  };
  std::ifstream in(kTestdata / "golden_frcnn.yaml");
  std::string good((std::istreambuf_iterator<char>(in)), {});
  for (const char* g : {"golden_frcnn_backbone.onnx", "golden_frcnn_box_head.onnx"}) fs::copy_file(kTestdata / g, dir.path() / g);
  const auto message = [](const fs::path& p) {
    try {
      FasterRcnn m(p);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK(message(dir.path() / "missing.yaml").find("missing.yaml") != std::string::npos);
  CHECK(message(write("unknown.yaml", good + "anchor_size: 3\n")).find("anchor_size") != std::string::npos);
  const auto bad_range = message(write("range.yaml", std::regex_replace(good, std::regex("min_size: 240"), "min_size: 0")));
  CHECK(bad_range.find("min_size") != std::string::npos);
  CHECK(message(write("ratios.yaml", std::regex_replace(good, std::regex("aspect_ratios: .*"), "aspect_ratios: [1.0]")))
            .find("aspect_ratios") != std::string::npos);
  write("golden_frcnn_box_head.onnx", "not a graph");
  CHECK(message(write("corrupt.yaml", good)).find("golden_frcnn_box_head.onnx") != std::string::npos);
}

TEST_CASE("detect_frcnn.onnx conforms") {
  combmap::testing::ConformanceSpec spec;
  spec.stage = "detect_frcnn.onnx";
  spec.params_yaml = GoldenParams();
  spec.bad_params = {{"{min_score: 2}", "min_score"}, {"{nms_iou: -0.1}", "nms_iou"}, {"{window_overlap_mm: 60}", "window_overlap_mm"}};
  spec.make_inputs = [](std::uint64_t seed) {
    std::vector<combmap::testing::InputSet> in;
    in.push_back({{"tile", {combmap::Packet::Make(SimulatedTile(static_cast<int>(seed % 20)))}}});
    return in;
  };
  spec.make_empty_input = [] { return combmap::testing::InputSet{{"tile", {combmap::Packet::Make(combmap::Tile{})}}}; };
  COMBMAP_CHECK_CONFORMANCE(spec);
}
