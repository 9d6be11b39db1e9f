// Every shipped pipeline (pipelines/*.yaml) that needs no outside data runs, each variant too,
// for a scan or two on a small patch of comb (`--set`), with the shipped models: so every model
// in models/ that a pipeline names (YOLO, Faster R-CNN, the descriptor, the width-16 classifier,
// the confusion matrices) is loaded and run by a test. Slow (a few minutes on 2 cores): ctest
// label slow.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "combmap/csv.hpp"
#include "combmap/map_io.hpp"
#include "combmap/pipeline.hpp"
#include "combmap/season_time.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using combmap::test::RunCli;

namespace {

const fs::path kPipelines = fs::path(COMBMAP_FIXTURE_DIR) / ".." / ".." / "pipelines";

// The pipelines that read what only a user has (a recording folder, a bag, the gantry itself, a
// real comb photo of ../shared).
const std::set<std::string> kNeedOutsideData = {"folder.yaml", "live.yaml", "rosbag.yaml", "ros_live.yaml",
                                                "real_texture.yaml"};

// A 2 x 2-tile patch near the brood nest, two scans, the map from the first: what each run is
// shortened to (node ids as the shipped pipelines name them).
const std::string kSmallPatch = "--set 'gantry.scan_region_side0_mm=[150, 80, 200, 110]' --set gantry.max_scans=2";
const std::map<std::string, std::string> kShortened = {
    {"default.yaml", kSmallPatch + " --set map.initial_scans=1"},
    {"week.yaml", kSmallPatch + " --set map.initial_scans=1"},
    {"detection.yaml", kSmallPatch},
    {"registration.yaml", kSmallPatch},
    {"burst.yaml", kSmallPatch},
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

// A column of a CSV's last row, by name ("" when absent).
std::string LastCsvField(const fs::path& file, const std::string& column) {
  std::ifstream in(file);
  std::string line, last;
  std::vector<std::string> header, row;
  std::getline(in, line);
  combmap::csv::SplitRecord(line, &header);
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  combmap::csv::SplitRecord(last, &row);
  for (std::size_t i = 0; i < header.size() && i < row.size(); ++i)
    if (header[i] == column) return row[i];
  return "";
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
  // Both pipelines name season_epoch 2026-05-01: the run's times also say it in ISO-8601 UTC.
  const std::string utc = combmap::SeasonTimeUtc(map.time_days, combmap::ParseIsoUtc("2026-05-01T00:00:00Z"));
  CHECK(utc.rfind("2026-05-0", 0) == 0);
  CHECK(nlohmann::json::parse(std::ifstream(out / "map_diagnostics.json"))["time_utc"] == utc);
  CHECK(LastCsvField(out / "map_metrics.csv", "time_utc") == utc);
  CHECK(LastCsvField(out / "colony_counts.csv", "time_utc") == utc);
}

// The last row of a run's map_metrics.csv, by column name.
std::map<std::string, double> LastMapMetrics(const fs::path& out) {
  std::ifstream in(out / "map_metrics.csv");
  REQUIRE(in);
  std::string header, line, last;
  std::getline(in, header);
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  std::map<std::string, double> row;
  std::stringstream names(header), values(last);
  for (std::string name, value; std::getline(names, name, ',') && std::getline(values, value, ',');)
    row[name] = value.empty() ? 0 : std::stod(value);
  return row;
}

}  // namespace

TEST_SUITE_BEGIN("slow");

// Issue 14: a cell capped before the first scan (capped brood, honey) is in the map, and its
// belief says so. The brood-nest patch of world 102 over four scans (1.5 days): cells capped at
// the last scan were capped at the first (capping lasts 8-13 days), and the open-cell detector
// finds none. Cells are judged after 3 views here, so that two days confirm them. Measured: 38
// capped cells matched with the lattice (89.5 % called capped brood or honey), 4 without.
TEST_CASE("cells capped before the first scan are mapped as capped brood or honey with lattice.complete, and not without it") {
  const fs::path pipeline = kPipelines / "default.yaml";
  std::map<std::string, std::map<std::string, double>> metrics;
  for (const std::string variant : {"base", "open_only"}) {
    combmap::testing::TempDir out;
    const auto r = RunCli("run " + pipeline.string() + " --variant " + variant + " --quiet --out " + out.path().string() +
                          " --set 'gantry.scan_region_side0_mm=[150, 80, 200, 110]' --set gantry.max_scans=4"
                          " --set map.initial_scans=1 --set map.confirm_views=3");
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    metrics[variant] = LastMapMetrics(out.path());
  }
  const auto& on = metrics["base"];
  const auto& off = metrics["open_only"];
  MESSAGE("capped cells matched: ", on.at("capped_cells"), " (lattice) vs ", off.at("capped_cells"), " (open only); capped accuracy ",
          100 * on.at("capped_accuracy"), " %; coverage ", 100 * on.at("coverage"), " vs ", 100 * off.at("coverage"), " %");
  CHECK(on.at("capped_cells") >= 20);
  CHECK(on.at("capped_cells") >= 3 * off.at("capped_cells"));
  CHECK(on.at("capped_accuracy") >= 0.8);
  CHECK(on.at("coverage") > off.at("coverage"));
  CHECK(on.at("spurious_share") <= 0.02);
}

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

TEST_CASE("pipelines/burst.yaml runs with the shipped detector, every fusion") {
  RunEveryVariant("burst.yaml", [](const fs::path& out) {
    CHECK(fs::file_size(out / "detection_metrics.txt") > 0);
    CHECK(fs::file_size(out / "cell_counts.csv") > 0);
  });
}

TEST_CASE("pipelines/registration.yaml runs, every variant") {
  RunEveryVariant("registration.yaml", [](const fs::path& out) { CHECK(!fs::is_empty(out)); });
}

TEST_SUITE_END();
