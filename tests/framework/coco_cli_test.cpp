// COCO through the CLI as another tool would read it: `combmap detect --gt` writes the ground
// truth's image ids and a COCO image-info file, `combmap eval detection --coco --json` scores them.
#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <set>

#include "test_util.hpp"

using combmap::test::RunCli;
namespace fs = std::filesystem;

TEST_CASE("combmap detect --gt takes the ground truth's image ids; eval detection --coco --json scores them") {
  combmap::testing::TempDir dir;
  // Full-size tiles (smaller ones hold too few open cells to score); the train split has images.
  const auto exported = RunCli("dataset export --kind detection --out " + dir.path().string() +
                               " --set days=1 --set max_tiles_per_scan=2");
  INFO(exported.output);
  REQUIRE(exported.exit_code == 0);
  const fs::path set = dir.path() / "detection";
  const fs::path gt_file = set / "annotations" / "train.json";
  const auto gt = nlohmann::json::parse(std::ifstream(gt_file));
  REQUIRE(gt["images"].size() >= 1);
  std::set<std::int64_t> gt_ids;
  std::string images;
  for (const auto& img : gt["images"]) {
    gt_ids.insert(img["id"].get<std::int64_t>());
    images += " " + (set / img["file_name"].get<std::string>()).string();
  }
  const double scale_um = 1000 * gt["images"][0]["scale_mm_per_px"].get<double>();
  const auto out = dir.path() / "det";
  const auto det = RunCli("detect --detector cht --scale " + std::to_string(scale_um) + " --gt " + gt_file.string() +
                          " --out " + out.string() + images);
  INFO(det.output);
  REQUIRE(det.exit_code == 0);

  // Every result names an image of the ground truth by its id; images.json is COCO-shaped.
  const auto results = nlohmann::json::parse(std::ifstream(out / "results.json"));
  REQUIRE(results.size() > 0);
  for (const auto& r : results) CHECK(gt_ids.count(r["image_id"].get<std::int64_t>()) == 1);
  const auto info = nlohmann::json::parse(std::ifstream(out / "images.json"));
  REQUIRE(info.contains("images"));
  CHECK(info["images"].size() == gt["images"].size());
  CHECK(info["images"][0]["id"] == gt["images"][0]["id"]);
  CHECK(info["categories"].size() == 2);

  // Results by id only (what pycocotools reads): the same figures as by file name.
  nlohmann::json by_id = results;
  for (auto& r : by_id) r.erase("file_name");
  std::ofstream(out / "results_by_id.json") << by_id.dump();
  const auto a = RunCli("eval detection --coco --max-dets 1,10,1000 --gt " + gt_file.string() + " --results " +
                        (out / "results.json").string() + " --json " + (out / "a.json").string());
  const auto b = RunCli("eval detection --coco --max-dets 1,10,1000 --gt " + gt_file.string() + " --results " +
                        (out / "results_by_id.json").string() + " --json " + (out / "b.json").string());
  INFO(a.output);
  REQUIRE(a.exit_code == 0);
  REQUIRE(b.exit_code == 0);
  CHECK(a.output.find("Average Precision  (AP) @[ IoU=0.50:0.95 | area=   all | maxDets=1000 ]") != std::string::npos);
  const auto ja = nlohmann::json::parse(std::ifstream(out / "a.json"));
  const auto jb = nlohmann::json::parse(std::ifstream(out / "b.json"));
  CHECK(ja["mode"] == "coco");
  CHECK(ja["stats"] == jb["stats"]);
  // CHT marks hundreds of circles a tile (capped and bee-covered cells too, which are no targets):
  // recall needs the cap of 1000, and the cap of 10 cuts it.
  CHECK(ja["stats"]["AR@1000"].get<double>() > 0.2);
  CHECK(ja["stats"]["AR@1000"].get<double>() > ja["stats"]["AR@10"].get<double>());
  CHECK(ja["stats"].size() == 12);

  // The thesis's figures get the same JSON output; an image the ground truth lacks is named.
  const auto thesis = RunCli("eval detection --gt " + gt_file.string() + " --results " + (out / "results.json").string() +
                             " --json " + (out / "t.json").string());
  CHECK(thesis.exit_code == 0);
  CHECK(nlohmann::json::parse(std::ifstream(out / "t.json"))["mode"] == "thesis");
  const auto bad = RunCli("detect --detector cht --scale 67 --gt " + gt_file.string() + " --out " + out.string() + " " +
                          (dir.path() / "elsewhere.png").string());
  CHECK(bad.exit_code != 0);
  CHECK(bad.output.find("elsewhere.png") != std::string::npos);
  CHECK(bad.output.find("not in the ground truth") != std::string::npos);
}
