// `combmap run --resume`: a map run killed mid-scan continues after the last saved scan and ends
// with exactly the map (byte for byte) and counts an uninterrupted run produces.
#include <doctest/doctest.h>

#include <fstream>
#include <iterator>

#include "test_util.hpp"

using combmap::test::Fixture;
using combmap::test::RunCli;

namespace {
std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
}  // namespace

TEST_CASE("a map run killed mid-scan resumes and ends with the uninterrupted run's map") {
  combmap::testing::TempDir straight, killed;
  const std::string pipeline = Fixture("pipelines/resume_map.yaml").string();
  const auto a = RunCli("run " + pipeline + " --quiet --out " + straight.path().string());
  INFO(a.output);
  REQUIRE(a.exit_code == 0);
  // Kill (SIGKILL: no flushing, no Close) as soon as the third scan's map is on disk.
  const std::string third = (killed.path() / "map" / "scan_000004.cmap").string();
  const auto k = RunCli("run " + pipeline + " --quiet --out " + killed.path().string() + " & pid=$!; " +
                        "for i in $(seq 600); do [ -e " + third + " ] && break; sleep 0.1; done; kill -9 $pid; wait $pid");
  CHECK(k.exit_code == 137);
  REQUIRE(std::filesystem::exists(third));
  CHECK_FALSE(std::filesystem::exists(killed.path() / "map_diagnostics.json"));  // it never finished
  const auto r = RunCli("run " + pipeline + " --quiet --resume --out " + killed.path().string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK(r.output.find("resumed after scan") != std::string::npos);
  CHECK(Slurp(straight.path() / "map" / "latest.cmap") == Slurp(killed.path() / "map" / "latest.cmap"));
  CHECK(Slurp(straight.path() / "colony_counts.csv") == Slurp(killed.path() / "colony_counts.csv"));
  CHECK(Slurp(straight.path() / "map_diagnostics.json") == Slurp(killed.path() / "map_diagnostics.json"));
}

TEST_CASE("resuming a run that saved nothing starts from the beginning") {
  combmap::testing::TempDir fresh;
  const auto r = RunCli("run " + Fixture("pipelines/resume_map.yaml").string() + " --quiet --resume --set gantry.season_days=1 --out " +
                        fresh.path().string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  CHECK(r.output.find("resumed after scan") == std::string::npos);
  CHECK(std::filesystem::exists(fresh.path() / "map" / "latest.cmap"));
}
