// `combmap run --resume`: a map run killed at a chosen tile (COMBMAP_TEST_KILL_AT, no timing)
// continues after the last saved scan and ends with every file an uninterrupted run writes; a
// finished run is left alone; a resume with a pipeline that changes results is refused.
#include <doctest/doctest.h>

#include <fstream>
#include <iterator>
#include <map>

#include "combmap/resume.hpp"
#include "test_util.hpp"

using combmap::test::Fixture;
using combmap::test::RunCli;

namespace fs = std::filesystem;

namespace {
std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Every file under `dir` (relative path -> bytes); run_summary.json holds wall times, so it is
// compared by the caller where it matters.
std::map<std::string, std::string> Files(const fs::path& dir, bool with_summary) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), dir).string();
    if (!with_summary && rel == "run_summary.json") continue;
    files[rel] = Slurp(e.path());
  }
  return files;
}

void CheckSameFiles(const fs::path& expected, const fs::path& actual) {
  const auto a = Files(expected, false), b = Files(actual, false);
  for (const auto& [name, bytes] : a) {
    CAPTURE(name);
    REQUIRE(b.count(name) == 1);
    CHECK(b.at(name) == bytes);
  }
  for (const auto& [name, bytes] : b) {
    CAPTURE(name);
    CHECK(a.count(name) == 1);
  }
}

const std::string kPipeline = Fixture("pipelines/resume_map.yaml").string();
// The same run with every kind of sink after the map (eval.map, viewer.rviz, viewer.pictures,
// viewer.review, map.counts).
const std::string kSinksPipeline = Fixture("pipelines/resume_sinks.yaml").string();

std::string Run(const fs::path& out, const std::string& extra = "", const std::string& pipeline = kPipeline) {
  return "run " + pipeline + " --quiet --out " + out.string() + (extra.empty() ? "" : " " + extra);
}
}  // namespace

// Every file is compared byte for byte except run_summary.json, which holds wall-clock times
// (and, resumed, the scan it resumed after): what a resumed run writes must equal what the
// uninterrupted one wrote, scores, markers bag, pictures and review pyramids included.
TEST_CASE("a run killed during the initial scans, between updates, in the last scan or before closing resumes to every file of the uninterrupted run") {
  combmap::testing::TempDir straight;
  const auto a = RunCli(Run(straight.path(), "", kSinksPipeline));
  INFO(a.output);
  REQUIRE(a.exit_code == 0);
  REQUIRE(fs::file_size(straight.path() / "markers.bag") > 10000);
  REQUIRE(fs::exists(straight.path() / "true_cells.csv"));
  // Side 0 numbers its scans 0, 2, 4, 6, 8; the initial map is made from scans 0 and 2. "close":
  // after every scan and the end of the stream, before the sinks close (the bag unindexed).
  for (const std::string kill_at : {"2.1", "6.1", "8.4", "close"}) {
    CAPTURE(kill_at);
    combmap::testing::TempDir killed;
    const auto k = RunCli(Run(killed.path(), "", kSinksPipeline), "COMBMAP_TEST_KILL_AT=" + kill_at);
    CHECK(k.exit_code == 137);  // SIGKILL: no flushing, no Close
    CHECK_FALSE(fs::exists(killed.path() / "run_summary.json"));  // it never finished
    const auto r = RunCli(Run(killed.path(), "--resume", kSinksPipeline));
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    if (kill_at != "2.1") CHECK(r.output.find("resumed after scan") != std::string::npos);
    if (kill_at == "close") CHECK(r.output.find("resumed after scan 8") != std::string::npos);
    CheckSameFiles(straight.path(), killed.path());
  }
}

TEST_CASE("a resume refused for a corrupt map/latest.cmap leaves every file of the run byte for byte as it was") {
  combmap::testing::TempDir dir;
  REQUIRE(RunCli(Run(dir.path(), "", kSinksPipeline), "COMBMAP_TEST_KILL_AT=6.1").exit_code == 137);
  const fs::path latest = dir.path() / "map" / "latest.cmap";
  REQUIRE(fs::file_size(latest) > 100);
  {
    std::fstream f(latest, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(60);
    f.write("\xff\xff\xff\xff", 4);  // the CRC of its section no longer matches
  }
  const auto before = Files(dir.path(), true);
  REQUIRE(before.count("markers.bag") == 1);
  REQUIRE(before.at("markers.bag").size() > 1000);  // what the killed run had written
  const auto r = RunCli(Run(dir.path(), "--resume", kSinksPipeline));
  INFO(r.output);
  CHECK(r.exit_code != 0);
  CHECK(r.output.find("latest.cmap") != std::string::npos);
  CHECK(r.output.find("node 'map' cannot resume") != std::string::npos);
  const auto after = Files(dir.path(), true);
  CHECK(after.size() == before.size());
  for (const auto& [name, bytes] : before) {
    CAPTURE(name);
    REQUIRE(after.count(name) == 1);
    CHECK(after.at(name) == bytes);
  }
}

TEST_CASE("resuming a finished run does nothing, says so and exits 0") {
  combmap::testing::TempDir dir;
  REQUIRE(RunCli(Run(dir.path())).exit_code == 0);
  const auto before = Files(dir.path(), true);
  const auto r = RunCli(Run(dir.path(), "--resume"));
  INFO(r.output);
  CHECK(r.exit_code == 0);
  CHECK(r.output.find("already finished with this pipeline: nothing to resume, nothing changed") != std::string::npos);
  CHECK(Files(dir.path(), true) == before);
}

TEST_CASE("a resume whose pipeline changes results is refused naming every key and touching nothing; --force goes on") {
  combmap::testing::TempDir dir;
  REQUIRE(RunCli(Run(dir.path()), "COMBMAP_TEST_KILL_AT=6.1").exit_code == 137);
  const auto before = Files(dir.path(), true);
  const auto refused = RunCli(Run(dir.path(), "--resume --set gantry.seed=99 --set map.initial_scans=3"));
  INFO(refused.output);
  CHECK(refused.exit_code == 2);
  CHECK(refused.output.find("gantry.seed: 5 -> 99") != std::string::npos);
  CHECK(refused.output.find("map.initial_scans: 2 -> 3") != std::string::npos);
  CHECK(refused.output.find("--force") != std::string::npos);
  CHECK(Files(dir.path(), true) == before);
  const auto forced = RunCli(Run(dir.path(), "--resume --force --set gantry.seed=99"));
  INFO(forced.output);
  CHECK(forced.exit_code == 0);
  CHECK(forced.output.find("warning: resuming with a changed pipeline (--force): gantry.seed: 5 -> 99") != std::string::npos);
}

TEST_CASE("resuming a run that saved nothing starts from the beginning") {
  combmap::testing::TempDir fresh;
  const auto r = RunCli(Run(fresh.path(), "--resume --set gantry.season_days=1"));
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK(r.output.find("nothing to resume") != std::string::npos);
  CHECK(r.output.find("resumed after scan") == std::string::npos);
  CHECK(fs::exists(fresh.path() / "map" / "latest.cmap"));
}

TEST_CASE("opencv_threads, like max_in_flight, changes no result: a resume may change it, a seed it may not") {
  const YAML::Node saved = YAML::Load("{version: 1, max_in_flight: 8, opencv_threads: 0, nodes: [{id: gantry, stage: gantry.sim, params: {seed: 5}}]}");
  const YAML::Node now = YAML::Load("{version: 1, max_in_flight: 4, opencv_threads: 1, nodes: [{id: gantry, stage: gantry.sim, params: {seed: 99}}]}");
  std::map<std::string, bool> changes;
  for (const auto& d : combmap::ComparePipelines(saved, now)) changes[d.key] = d.changes_results;
  CHECK(changes.size() == 3);
  CHECK(changes.at("opencv_threads") == false);
  CHECK(changes.at("max_in_flight") == false);
  CHECK(changes.at("gantry.seed") == true);
}
