// The combmap CLI as a user runs it: validate, inspect, compare, and Ctrl-C.
#include <doctest/doctest.h>

#include <fstream>

#include "test_util.hpp"

using combmap::test::Fixture;
using combmap::test::RunCli;

namespace {
std::string TestPlugins() { return "--plugin-path " + combmap::testing::TestPluginDir("testing").string(); }
}  // namespace

TEST_CASE("combmap validate reports every error with file:line:column and exits 2") {
  const auto r = RunCli("validate " + Fixture("invalid/many_errors.yaml").string() + " " + TestPlugins());
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("many_errors.yaml:5:21: error:") != std::string::npos);
  CHECK(r.output.find("3 errors") != std::string::npos);
}

TEST_CASE("combmap inspect lists stages and shows a stage's ports and parameters") {
  const auto all = RunCli("inspect " + TestPlugins());
  CHECK(all.exit_code == 0);
  CHECK(all.output.find("testing.delay") != std::string::npos);
  CHECK(all.output.find("example.dark_spots") != std::string::npos);
  const auto one = RunCli("inspect example.dark_spots");
  CHECK(one.output.find("min_radius_mm") != std::string::npos);
  CHECK(one.output.find("(0, 50]") != std::string::npos);
  const auto json = RunCli("inspect example.dark_spots --json");
  CHECK(json.output.find("\"type\": \"Detections\"") != std::string::npos);
  const auto bad = RunCli("inspect example.dark_spot");
  CHECK(bad.exit_code == 3);
  CHECK(bad.output.find("did you mean 'example.dark_spots'?") != std::string::npos);
}

TEST_CASE("combmap compare runs two variants on the same input and prints their metrics side by side") {
  combmap::testing::TempDir dir;
  const auto r = RunCli("compare " + Fixture("pipelines/compare_spots.yaml").string() +
                        " --variants strict,loose --quiet --out " + dir.path().string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const auto header = r.output.find("metric");
  REQUIRE(header != std::string::npos);
  CHECK(r.output.find("strict", header) != std::string::npos);
  CHECK(r.output.find("loose", header) != std::string::npos);
  CHECK(r.output.find("counts.cells ") != std::string::npos);
  CHECK(std::filesystem::exists(dir.path() / "compare.json"));
  CHECK(std::filesystem::exists(dir.path() / "strict" / "spot_counts.csv"));
  CHECK(std::filesystem::exists(dir.path() / "loose" / "spot_counts.csv"));
}

TEST_CASE("Ctrl-C finishes what is in flight, flushes and exits 130") {
  combmap::testing::TempDir dir;
  const auto r = RunCli("run " + Fixture("pipelines/long_run.yaml").string() + " " + TestPlugins() +
                        " --quiet --out " + dir.path().string() + " & pid=$!; sleep 1.5; kill -INT $pid; wait $pid");
  CHECK(r.exit_code == 130);
  std::ifstream keys(dir.path() / "keys.txt");
  std::string line, last;
  int n = 0;
  while (std::getline(keys, line)) {
    ++n;
    last = line;
  }
  CHECK(n > 10);
  CHECK(last == "end of stream");
  CHECK(std::filesystem::exists(dir.path() / "run_summary.json"));
}
