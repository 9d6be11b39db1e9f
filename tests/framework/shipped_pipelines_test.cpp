// Every shipped pipeline (pipelines/*.yaml) that needs no outside data runs, each variant too,
// for a scan or two on a small patch of comb (`--set`), with the shipped models: so every model
// in models/ that a pipeline names (YOLO, Faster R-CNN, the descriptor, the width-16 classifier,
// the confusion matrices) is loaded and run by a test. Slow (a few minutes on 2 cores): ctest
// label slow.
#include <doctest/doctest.h>

#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "combmap/map_io.hpp"
#include "combmap/pipeline.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using combmap::test::RunCli;

namespace {

const fs::path kPipelines = fs::path(COMBMAP_FIXTURE_DIR) / ".." / ".." / "pipelines";

// The pipelines that read what only a user has (a recording folder, a bag, the gantry itself).
const std::set<std::string> kNeedOutsideData = {"folder.yaml", "live.yaml", "rosbag.yaml", "ros_live.yaml"};

// A 2 x 2-tile patch near the brood nest, two scans, the map from the first: what each run is
// shortened to (node ids as the shipped pipelines name them).
const std::string kSmallPatch = "--set 'gantry.scan_region_side0_mm=[150, 80, 200, 110]' --set gantry.max_scans=2";
const std::map<std::string, std::string> kShortened = {
    {"default.yaml", kSmallPatch + " --set map.initial_scans=1"},
    {"week.yaml", kSmallPatch + " --set map.initial_scans=1"},
    {"detection.yaml", kSmallPatch},
    {"registration.yaml", kSmallPatch},
};

std::vector<std::string> VariantsOf(const fs::path& pipeline) {
  combmap::Diagnostics d;
  const auto spec = combmap::ParsePipelineFile(pipeline, &d);
  REQUIRE_MESSAGE(d.empty(), d.ToString());
  auto names = combmap::VariantNames(spec);
  names.insert(names.begin(), "base");
  return names;
}

// Runs every variant of one shipped pipeline, shortened; checks what each run must leave.
void RunEveryVariant(const std::string& file, const std::function<void(const fs::path& out)>& check) {
  const fs::path pipeline = kPipelines / file;
  REQUIRE(fs::exists(pipeline));
  for (const auto& variant : VariantsOf(pipeline)) {
    CAPTURE(variant);
    combmap::testing::TempDir out;
    const auto r = RunCli("run " + pipeline.string() + " --variant " + variant + " --quiet --out " + out.path().string() +
                          " " + kShortened.at(file));
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    CHECK(r.output.find("done: ") != std::string::npos);
    check(out.path());
  }
}

// A map pipeline's run: a map of cells after the second scan, scored against the truth.
void CheckMapRun(const fs::path& out) {
  const fs::path last = out / "map" / "latest.cmap";  // the second scan's (side 0 numbers its scans 0, 2, ...)
  REQUIRE(fs::exists(last));
  const combmap::CombMap map = combmap::ReadMapFile(last);
  CHECK(map.cells.size() > 50);  // detections became cells: the detector ran
  int classified = 0;
  for (const auto& c : map.cells) classified += c.observations > 0;
  CHECK(classified > 50);  // and the classifier's classes reached the filter
  CHECK(fs::exists(out / "map_metrics.txt"));
  CHECK(fs::exists(out / "colony_counts.csv"));
}

}  // namespace

TEST_SUITE_BEGIN("slow");

TEST_CASE("every shipped pipeline is run by this test or needs outside data") {
  for (const auto& entry : fs::directory_iterator(kPipelines)) {
    if (entry.path().extension() != ".yaml") continue;
    const std::string name = entry.path().filename().string();
    CAPTURE(name);
    CHECK((kShortened.count(name) == 1) != (kNeedOutsideData.count(name) == 1));
  }
}

TEST_CASE("pipelines/default.yaml runs with the shipped models, every variant") { RunEveryVariant("default.yaml", CheckMapRun); }

TEST_CASE("pipelines/week.yaml runs with the shipped models, every variant") { RunEveryVariant("week.yaml", CheckMapRun); }

TEST_CASE("pipelines/detection.yaml runs with the shipped detectors, every variant") {
  RunEveryVariant("detection.yaml", [](const fs::path& out) { CHECK(fs::file_size(out / "detection_metrics.txt") > 0); });
}

TEST_CASE("pipelines/registration.yaml runs, every variant") {
  RunEveryVariant("registration.yaml", [](const fs::path& out) { CHECK(!fs::is_empty(out)); });
}

TEST_SUITE_END();
