#include <doctest/doctest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "combmap/cell_truth.hpp"
#include "combmap/sim/datasets.hpp"
#include "combmap/sim/simulator.hpp"

using namespace combmap;
using namespace combmap::sim;
namespace fs = std::filesystem;

namespace {

// The check, shrunk: 5 days, 2 scans a day, one side, small tiles over a small region
// near the brood nest, a tile limit.
ExportOptions SmallOptions() {
  ExportOptions o;
  o.sim.seed = 3;
  o.sim.gantry.season_days = 5;
  o.sim.gantry.scans_per_day = 2;
  o.sim.render.image_width_px = 320;
  o.sim.render.image_height_px = 240;
  o.sim.gantry.tile_overlap = 0.2;
  o.sim.gantry.scan_region_side0_mm = {150, 80, 230, 130};  // 5 x 4 tiles
  o.dataset.days = 5;
  o.dataset.max_tiles_per_scan = 12;
  o.dataset.split_region_mm = 8;
  o.dataset.map_initial_scans = 5;
  return o;
}

const std::vector<DatasetKind> kAll = {DatasetKind::kDetection, DatasetKind::kClassification, DatasetKind::kTriplets,
                                       DatasetKind::kTilePairs, DatasetKind::kMapPairs};

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("combmap_datasets_test_" + std::to_string(::getpid()));
  TempDir() { fs::remove_all(path); }
  ~TempDir() { fs::remove_all(path); }
};

struct Exported {
  TempDir dir;
  ExportSummary summary;
};

// One export shared by the cases of a run (rendering is the slow part). How long it takes is
// a benchmark's business (combmap_bench_export), not a test's.
const Exported& Shared() {
  static Exported e = [] {
    Exported x;
    x.summary = ExportDatasets(SmallOptions(), kAll, x.dir.path / "a", "test");
    return x;
  }();
  return e;
}
fs::path Root() { return Shared().dir.path / "a"; }

std::vector<std::map<std::string, std::string>> ReadCsv(const fs::path& file) {
  std::ifstream in(file);
  REQUIRE(in);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string f; std::getline(hs, f, ',');) header.push_back(f);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::map<std::string, std::string> row;
    std::size_t i = 0;
    for (std::string f; std::getline(ss, f, ',') && i < header.size(); ++i) row[header[i]] = f;
    REQUIRE(row.size() == header.size());
    rows.push_back(std::move(row));
  }
  return rows;
}

nlohmann::json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  REQUIRE(in);
  return nlohmann::json::parse(in);
}

// The cell id in a crop file name c<id>_s<scan>_t<tile>.png.
std::int64_t CellOfFile(const std::string& file) {
  const auto name = fs::path(file).filename().string();
  return std::stoll(name.substr(1, name.find('_') - 1));
}

}  // namespace

// Every case reads the one export Shared() makes per process: ctest runs them as one test.
TEST_SUITE_BEGIN("one process: dataset export");

TEST_CASE("a 5-day, 2-scans-a-day run of one side exports every dataset") {
  const auto& e = Shared();
  CHECK(e.summary.scans == 10);
  CHECK(e.summary.tiles_rendered > 100);
  for (auto k : kAll) {
    const fs::path d = Root() / std::string(ToString(k));
    CHECK(fs::exists(d / "README.md"));
    CHECK(fs::exists(d / "options.yaml"));
  }
  const auto& c = e.summary.counts;
  CHECK(c.at(DatasetKind::kDetection).Total("fully_visible") > 0);
  CHECK(c.at(DatasetKind::kDetection).Total("partially_occluded") > 0);
  CHECK(c.at(DatasetKind::kClassification).Total("crops") > 0);
  CHECK(c.at(DatasetKind::kClassification).Total("capped_brood") + c.at(DatasetKind::kClassification).Total("honey") > 0);
  CHECK(c.at(DatasetKind::kTriplets).Total("triplets") > 0);
  CHECK(c.at(DatasetKind::kTriplets).Total("hard negatives") > 0);
  CHECK(c.at(DatasetKind::kTilePairs).Total("horizontal") > 0);
  CHECK(c.at(DatasetKind::kTilePairs).Total("vertical") > 0);
  CHECK(c.at(DatasetKind::kTilePairs).Total("temporal") > 0);
  // Map pairs: every tile taken (not missing) of the five scans after the initial five.
  const HiveSimulator sim(SmallOptions().sim);
  int later_tiles = 0, scan = 0;
  for (const auto& p : sim.PlanScans()) {
    if (p.side != 0 || scan++ < 5) continue;
    for (int j = 0; j < 12; ++j) later_tiles += !p.tiles[j].missing;
  }
  CHECK(c.at(DatasetKind::kMapPairs).Total("pairs") == later_tiles);
  for (int s = 0; s < 3; ++s) CHECK(c.at(DatasetKind::kDetection).per_split[s].at("images") > 0);
}

TEST_CASE("detection: COCO JSON is valid and its boxes are the cells in view of the ground truth, open and capped") {
  const HiveSimulator sim(SmallOptions().sim);
  std::map<std::int64_t, ScanPlan> plans;
  for (auto& p : sim.PlanScans()) plans[p.scan_id] = p;
  std::set<int> tiles_seen[3];
  std::set<std::int64_t> image_ids, annotation_ids;
  for (int s = 0; s < 3; ++s) {
    const auto j = ReadJson(Root() / "detection" / "annotations" / (std::string(kSplitNames[s]) + ".json"));
    REQUIRE(j.contains("images"));
    REQUIRE(j.contains("annotations"));
    REQUIRE(j["categories"].size() == 2);
    CHECK(j["categories"][0]["id"] == 1);
    CHECK(j["categories"][0]["name"] == "fully_visible");
    CHECK(j["categories"][1]["id"] == 2);
    CHECK(j["categories"][1]["name"] == "partially_occluded");
    std::map<std::int64_t, std::vector<nlohmann::json>> by_image;
    for (const auto& a : j["annotations"]) {
      CHECK(annotation_ids.insert(a["id"].get<std::int64_t>()).second);
      by_image[a["image_id"].get<std::int64_t>()].push_back(a);
    }
    int checked = 0;
    for (const auto& im : j["images"]) {
      const auto id = im["id"].get<std::int64_t>();
      CHECK(image_ids.insert(id).second);
      const int tile = im["tile_index"].get<int>();
      tiles_seen[s].insert(tile);
      const cv::Mat png = cv::imread((Root() / "detection" / im["file_name"].get<std::string>()).string(), cv::IMREAD_UNCHANGED);
      REQUIRE(!png.empty());
      CHECK(png.cols == im["width"].get<int>());
      CHECK(png.rows == im["height"].get<int>());
      CHECK(png.type() == CV_8UC1);
      if (checked++ >= 3) continue;  // re-rendering every tile would be slow; three per split
      const Tile t = sim.RenderTile(plans.at(im["scan_id"].get<std::int64_t>()), tile);
      std::map<std::int64_t, const CellTruth*> open;
      for (const auto& c : t.ground_truth->cells)
        if (combmap::InView(c)) open[c.cell_id] = &c;  // detection_cells "all": open and capped
      const auto& anns = by_image[id];
      CHECK(anns.size() == open.size());
      for (const auto& a : anns) {
        const auto it = open.find(a["cell_id"].get<std::int64_t>());
        REQUIRE(it != open.end());
        const CellTruth& c = *it->second;
        CHECK(a["category_id"] == (c.visibility == CellVisibility::kFullyVisible ? 1 : 2));
        CHECK(a["iscrowd"] == 0);
        const auto& b = a["bbox"];
        const double x0 = std::max(0.0, c.centre_px.x() - c.radius_px), y0 = std::max(0.0, c.centre_px.y() - c.radius_px);
        const double x1 = std::min(320.0, c.centre_px.x() + c.radius_px), y1 = std::min(240.0, c.centre_px.y() + c.radius_px);
        CHECK(std::abs(b[0].get<double>() - x0) < 0.011);
        CHECK(std::abs(b[1].get<double>() - y0) < 0.011);
        CHECK(std::abs(b[2].get<double>() - (x1 - x0)) < 0.011);
        CHECK(std::abs(b[3].get<double>() - (y1 - y0)) < 0.011);
        CHECK(std::abs(a["area"].get<double>() - b[2].get<double>() * b[3].get<double>()) < 0.011);
      }
    }
  }
  // Split by tile index: a grid position never appears in two splits.
  for (int s = 0; s < 3; ++s)
    for (int r = s + 1; r < 3; ++r)
      for (int t : tiles_seen[s]) CHECK(tiles_seen[r].count(t) == 0);
}

TEST_CASE("classification: crops are 128 x 128 grey, sequences are sorted and no cell is in two splits") {
  std::map<std::int64_t, int> split_of_cell;
  std::set<std::string> classes;
  for (int s = 0; s < 3; ++s) {
    const auto rows = ReadCsv(Root() / "classification" / std::string(kSplitNames[s]) / "labels.csv");
    CHECK(!rows.empty());
    std::pair<std::int64_t, double> last{-1, -1};
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const auto& r = rows[i];
      const auto cell = std::stoll(r.at("cell_id"));
      const auto [it, fresh] = split_of_cell.emplace(cell, s);
      CHECK(it->second == s);
      CHECK(std::stoll(r.at("sequence_id")) == cell);  // side 0
      const std::pair<std::int64_t, double> key{cell, std::stod(r.at("time_days"))};
      CHECK(key >= last);
      last = key;
      CHECK(r.at("visibility") != "hidden_by_bee");
      if (r.at("visibility") == "capped") CHECK((r.at("class") == "capped_brood" || r.at("class") == "honey"));
      classes.insert(r.at("class"));
      CHECK(CellOfFile(r.at("file")) == cell);
      if (i < 5) {
        const cv::Mat crop = cv::imread((Root() / "classification" / r.at("file")).string(), cv::IMREAD_UNCHANGED);
        REQUIRE(!crop.empty());
        CHECK(crop.cols == 128);
        CHECK(crop.rows == 128);
        CHECK(crop.type() == CV_8UC1);
      }
    }
  }
  CHECK(classes.size() >= 4);
}

TEST_CASE("triplets: positives are the anchor's cell at another scan, negatives another cell of the split") {
  int hard = 0, total = 0;
  for (int s = 0; s < 3; ++s) {
    const auto rows = ReadCsv(Root() / "triplets" / std::string(kSplitNames[s]) / "triplets.csv");
    for (const auto& r : rows) {
      ++total;
      const auto anchor = std::stoll(r.at("anchor_cell_id"));
      CHECK(CellOfFile(r.at("anchor")) == anchor);
      CHECK(CellOfFile(r.at("positive")) == anchor);
      CHECK(CellOfFile(r.at("negative")) != anchor);
      CHECK(CellOfFile(r.at("negative")) == std::stoll(r.at("negative_cell_id")));
      CHECK(r.at("anchor_scan") != r.at("positive_scan"));
      for (const char* f : {"anchor", "positive", "negative"}) {
        CHECK(r.at(f).rfind(std::string(kSplitNames[s]) + "/", 0) == 0);
        CHECK(fs::exists(Root() / "triplets" / r.at(f)));
      }
      if (r.at("hard_negative") == "1") {
        ++hard;
        CHECK(std::stod(r.at("negative_distance_mm")) < 1.5 * 6.5);
      }
    }
  }
  CHECK(total > 0);
  CHECK(hard > total / 4);
}

TEST_CASE("tile pairs: the true translation is the difference of the true positions") {
  const auto o = SmallOptions();
  const HiveSimulator sim(o.sim);
  const auto grid = sim.Grid(0);
  int pairs = 0, with_shared = 0;  // a 20 % overlap of 21 mm wide tiles is about one cell wide
  for (int s = 0; s < 3; ++s) {
    const auto is1 = ReadCsv(Root() / "tile-pairs" / "IS1" / (std::string(kSplitNames[s]) + ".csv"));
    const auto is2 = ReadCsv(Root() / "tile-pairs" / "IS2" / (std::string(kSplitNames[s]) + ".csv"));
    const auto ip1 = ReadJson(Root() / "tile-pairs" / "IP1" / (std::string(kSplitNames[s]) + ".json"));
    REQUIRE(is1.size() == is2.size());
    REQUIRE(ip1["pairs"].size() == is1.size());
    for (std::size_t i = 0; i < is1.size(); ++i) {
      ++pairs;
      const auto& r = is1[i];
      auto num = [&](const char* k) { return std::stod(r.at(k)); };
      CHECK(std::abs(num("true_translation_x_mm") - (num("true_b_x_mm") - num("true_a_x_mm"))) < 2e-4);
      CHECK(std::abs(num("true_translation_y_mm") - (num("true_b_y_mm") - num("true_a_y_mm"))) < 2e-4);
      CHECK(std::abs(num("true_translation_x_px") * 0.067 - num("true_translation_x_mm")) < 1e-3);
      const auto& ta = grid.tiles[std::stoi(r.at("tile_a"))].true_position_mm;
      const auto& tb = grid.tiles[std::stoi(r.at("tile_b"))].true_position_mm;
      CHECK(std::abs(num("true_translation_x_mm") - (tb - ta).x()) < 2e-4);
      CHECK(std::abs(num("true_translation_y_mm") - (tb - ta).y()) < 2e-4);
      // Same pair, same truth, other odometry.
      CHECK(is2[i].at("pair_id") == r.at("pair_id"));
      CHECK(is2[i].at("true_translation_x_mm") == r.at("true_translation_x_mm"));
      CHECK(fs::exists(Root() / "tile-pairs" / r.at("image_a")));
      CHECK(fs::exists(Root() / "tile-pairs" / r.at("image_b")));
      const auto& p = ip1["pairs"][i];
      std::set<std::int64_t> a, b;
      for (const auto& c : p["cells_a"]) a.insert(c["cell_id"].get<std::int64_t>());
      for (const auto& c : p["cells_b"]) b.insert(c["cell_id"].get<std::int64_t>());
      for (const auto& id : p["shared_cell_ids"]) CHECK((a.count(id.get<std::int64_t>()) && b.count(id.get<std::int64_t>())));
      with_shared += !p["shared_cell_ids"].empty();
    }
  }
  CHECK(pairs > 0);
  CHECK(with_shared > pairs / 4);
}

TEST_CASE("same seed, any thread count -> identical files; bad options name the field") {
  const auto& e = Shared();
  auto o = SmallOptions();
  o.dataset.threads = 1;
  const fs::path b = e.dir.path / "b";
  ExportDatasets(o, kAll, b, "test");
  int files = 0;
  for (const auto& f : fs::recursive_directory_iterator(Root())) {
    if (!f.is_regular_file()) continue;
    const fs::path rel = fs::relative(f.path(), Root());
    const fs::path other = b / rel;
    REQUIRE_MESSAGE(fs::exists(other), rel.string());
    if (rel.filename() == "README.md" || rel.filename() == "options.yaml") continue;  // they quote `threads`
    std::ifstream x(f.path(), std::ios::binary), y(other, std::ios::binary);
    const std::string sx((std::istreambuf_iterator<char>(x)), {}), sy((std::istreambuf_iterator<char>(y)), {});
    CHECK_MESSAGE(sx == sy, rel.string());
    ++files;
  }
  CHECK(files > 100);

  ExportOptions bad = SmallOptions();
  bad.dataset.split = {0.5, 0.2, 0.2};
  Diagnostics d;
  CheckExportOptions(bad, &d);
  REQUIRE(d.size() == 1);
  CHECK(d.items()[0].message.find("split") != std::string::npos);
  bad = SmallOptions();
  bad.dataset.days = 6;
  Diagnostics d2;
  CheckExportOptions(bad, &d2);
  REQUIRE(d2.size() == 1);
  CHECK(d2.items()[0].message.find("season_days") != std::string::npos);

  // One flat map: simulator and dataset names mixed, unknown names rejected with a guess.
  ExportOptions loaded;
  Diagnostics d3;
  LoadExportParams(YAML::Load("{image_width_px: 320, crop_output_px: 64, side: 1}"), "--set", &loaded, &d3);
  CHECK(d3.empty());
  CHECK(loaded.sim.render.image_width_px == 320);
  CHECK(loaded.dataset.crop_output_px == 64);
  CHECK(loaded.dataset.side == 1);
  LoadExportParams(YAML::Load("{crop_outptu_px: 64}"), "--set", &loaded, &d3);
  REQUIRE(d3.size() == 1);
  CHECK(d3.items()[0].hint.find("crop_output_px") != std::string::npos);
}

TEST_SUITE_END();
