// Every validation error kind, one fixture each: the message names the node, the key and the
// line, and validation reports every error at once before anything runs.
#include <doctest/doctest.h>

#include <fstream>

#include "test_util.hpp"

using combmap::test::Fixture;
using combmap::test::TestRegistry;

namespace {
std::string Validate(const std::string& fixture, std::vector<std::string> overrides = {}) {
  combmap::Diagnostics d;
  auto spec = combmap::ParsePipelineFile(Fixture("invalid/" + fixture), &d);
  for (const auto& o : overrides) combmap::ApplyOverride(&spec, o, &d);
  if (d.empty()) combmap::ValidatePipeline(spec, TestRegistry(), &d);
  return d.ToString();
}

void CheckReports(const std::string& fixture, const std::string& line_col, const std::vector<std::string>& parts) {
  const auto errors = Validate(fixture);
  INFO(errors);
  CHECK(errors.find(fixture + ":" + line_col + ": error:") != std::string::npos);
  for (const auto& p : parts) CHECK(errors.find(p) != std::string::npos);
}
}  // namespace

TEST_CASE("unknown stage: names the node and suggests the closest stage") {
  CheckReports("unknown_stage.yaml", "6:12",
               {"node 'record': unknown stage 'testing.order_recordr'", "did you mean 'testing.order_recorder'?",
                "searched:"});
}

TEST_CASE("unknown parameter: names node and key, suggests the closest") {
  CheckReports("unknown_param.yaml", "7:7", {"node 'source': unknown parameter 'tils'", "did you mean 'tiles'?"});
}

TEST_CASE("mistyped parameter: names the expected type and the value") {
  CheckReports("mistyped_param.yaml", "6:14", {"node 'source': parameter 'scans': expected an integer, got 'many'"});
}

TEST_CASE("value out of range: names the value and the bound") {
  CheckReports("out_of_range.yaml", "9:15", {"node 'delay': parameter 'max_ms': max_ms = -3 is below the bound: must be >= 0"});
}

TEST_CASE("cross-field constraint: the options' IsValid names both fields") {
  CheckReports("cross_field.yaml", "8:13", {"node 'delay': max_ms = 2 must be >= min_ms = 5"});
}

TEST_CASE("unknown input port: names the port and suggests the stage's own") {
  CheckReports("unknown_port.yaml", "7:33",
               {"node 'record': stage 'testing.order_recorder' has no input port 'tiles'", "did you mean 'tile'?"});
}

TEST_CASE("unknown output port of the producer") {
  CheckReports("unknown_output_port.yaml", "7:20",
               {"node 'record': input 'tile' names port 'tiles' of node 'source'", "did you mean 'tile'?"});
}

TEST_CASE("input without producer: the named node does not exist") {
  CheckReports("no_producer.yaml", "7:20", {"node 'record': input 'tile' names node 'camera', which does not exist"});
}

TEST_CASE("a required input left unconnected has no producer") {
  CheckReports("unconnected_input.yaml", "5:5", {"node 'record': input 'tile' (Tile) has no producer"});
}

TEST_CASE("port type mismatch: names both types") {
  CheckReports("type_mismatch.yaml", "10:20",
               {"node 'record': input 'tile' takes Tile, but spots/detections produces Detections"});
}

TEST_CASE("cycle: names the nodes on it") {
  const auto errors = Validate("cycle.yaml");
  INFO(errors);
  CHECK(errors.find("inputs form a cycle") != std::string::npos);
  CHECK(errors.find("'b'") != std::string::npos);
  CHECK(errors.find("c") != std::string::npos);
}

TEST_CASE("unknown keys at the top and in a node are errors, not ignored") {
  const auto errors = Validate("unknown_key.yaml");
  INFO(errors);
  CHECK(errors.find("unknown_key.yaml:2:1: error: pipeline: unknown key 'max_inflight' (hint: did you mean 'max_in_flight'?)") != std::string::npos);
  CHECK(errors.find("unknown_key.yaml:6:5: error: node 'source': unknown key 'concurency' (hint: did you mean 'concurrency'?)") != std::string::npos);
}

TEST_CASE("a scan-ordered stage refuses concurrency above 1") {
  CheckReports("ordered_concurrency.yaml", "8:18", {"node 'record'", "keeps state across scans", "concurrency 2"});
}

TEST_CASE("YAML syntax errors carry their position") {
  const auto errors = Validate("syntax.yaml");
  CHECK(errors.find("syntax.yaml:") != std::string::npos);
  CHECK(errors.find("YAML syntax") != std::string::npos);
}

TEST_CASE("every error of a file is reported at once") {
  combmap::Diagnostics d;
  auto spec = combmap::ParsePipelineFile(Fixture("invalid/many_errors.yaml"), &d);
  combmap::ValidatePipeline(spec, TestRegistry(), &d);
  INFO(d.ToString());
  CHECK(d.size() == 3);
  CHECK(d.ToString().find("scans = -1") != std::string::npos);
  CHECK(d.ToString().find("unknown stage 'testing.dealy'") != std::string::npos);
  CHECK(d.ToString().find("names node 'nowhere'") != std::string::npos);
}

TEST_CASE("--set overrides go through the same checks and name the override") {
  combmap::Diagnostics d;
  auto spec = combmap::ParsePipelineFile(Fixture("invalid/out_of_range.yaml"), &d);
  combmap::ApplyOverride(&spec, "delay.max_ms=4", &d);
  combmap::ApplyOverride(&spec, "source.scans=lots", &d);
  combmap::ApplyOverride(&spec, "sorce.tiles=3", &d);
  combmap::ApplyOverride(&spec, "nodot", &d);
  combmap::ValidatePipeline(spec, TestRegistry(), &d);
  const auto errors = d.ToString();
  INFO(errors);
  CHECK(errors.find("max_ms = -3") == std::string::npos);  // the override fixed it
  CHECK(errors.find("--set source.scans=lots:1:1: error: node 'source': parameter 'scans': expected an integer, got 'lots'") != std::string::npos);
  CHECK(errors.find("no node 'sorce' in the pipeline (hint: did you mean 'source'?)") != std::string::npos);
  CHECK(errors.find("an override is node.param=value") != std::string::npos);
}

TEST_CASE("the effective pipeline has every parameter with its value") {
  auto spec = combmap::test::ParseValid(
      "version: 1\nnodes:\n  - {id: s, stage: testing.counter_source, params: {scans: 3}}\n"
      "  - {id: r, stage: testing.order_recorder, inputs: {tile: s/tile}}\n");
  const auto eff = combmap::EffectivePipeline(spec, TestRegistry());
  CHECK(eff["nodes"][0]["params"]["scans"].as<int>() == 3);
  CHECK(eff["nodes"][0]["params"]["tiles"].as<int>() == 5);
  CHECK(eff["nodes"][1]["params"]["sleep_ms"].as<double>() == 0.0);
}

TEST_CASE("with a stage-replacing variant in use, the node's other variants are still checked against its own stage") {
  combmap::testing::TempDir dir;
  const auto file = dir.path() / "variants.yaml";
  std::ofstream(file) << "version: 1\nnodes:\n"
                         "  - id: gantry\n    stage: gantry.sim\n    params: {side: 0, season_days: 1}\n"
                         "  - id: detect\n    stage: example.dark_spots\n    inputs: {tile: gantry/tile}\n"
                         "variants:\n  detect:\n"
                         "    strict: {params: {threshold: 45}}\n"
                         "    hough: {stage: detect_cht.hough, params: {contrast: equalize}}\n";
  for (const std::string variant : {"strict", "hough"}) {
    combmap::Diagnostics d;
    auto spec = combmap::ParsePipelineFile(file, &d);
    combmap::ApplyVariant(&spec, variant, &d);
    combmap::ValidatePipeline(spec, TestRegistry(), &d);
    INFO(variant, ": ", d.ToString());
    CHECK(d.empty());
  }
}

TEST_CASE("a key given twice in one map is an error naming both lines, in params and in a node") {
  CheckReports("duplicate_keys.yaml", "5:34", {"key 'scans' appears twice in the same map (first on line 5)"});
  CheckReports("duplicate_keys.yaml", "8:5", {"key 'stage' appears twice in the same map (first on line 7)"});
}

TEST_CASE("a pipeline without nodes, or without a source, is invalid at validation") {
  combmap::Diagnostics d;
  auto spec = combmap::ParsePipelineText("version: 1\nnodes: []\n", "empty.yaml", &d);
  combmap::ValidatePipeline(spec, TestRegistry(), &d);
  CHECK(d.ToString().find("the pipeline has no source stage") != std::string::npos);
}

TEST_CASE("season_epoch: a time that is not ISO-8601, or out of range, is an error naming the key, the text and the bound") {
  const auto errors = [](const std::string& epoch) {
    combmap::Diagnostics d;
    const auto spec = combmap::ParsePipelineText("version: 1\nseason_epoch: " + epoch +
                                                     "\nnodes:\n  - id: source\n    stage: testing.counter_source\n",
                                                 "epoch.yaml", &d);
    return std::make_pair(d.ToString(), spec.season_epoch_unix_s);
  };
  const auto [fine, epoch_unix_s] = errors("2026-05-01T00:00:00Z");
  CHECK(fine.empty());
  CHECK(epoch_unix_s == 1777593600);
  CHECK(errors("2026-05-01T02:00:00+02:00").second == 1777593600);  // an offset is honoured
  for (const char* text : {"May 2026", "2026-13-01", "2026-02-30", "2026-05-01T25:00:00Z", "[2026, 5, 1]"}) {
    INFO(text);
    const auto message = errors(text).first;
    CHECK(message.find("epoch.yaml:2:") != std::string::npos);
    CHECK(message.find("season_epoch: ") != std::string::npos);
  }
  CHECK(errors("May 2026").first.find("'May 2026' is not an ISO-8601 time") != std::string::npos);
  for (const char* text : {"1969-12-31T23:59:59Z", "2100-01-01", "0001-01-01"}) {
    INFO(text);
    const auto message = errors(text).first;
    CHECK(message.find("epoch.yaml:2:") != std::string::npos);
    CHECK(message.find(std::string("season_epoch: '") + text + "' is out of range") != std::string::npos);
    CHECK(message.find("from 1970-01-01T00:00:00Z") != std::string::npos);
  }
  CHECK(errors("2099-12-31T23:59:59Z").first.empty());
}

TEST_CASE("opencv_threads: a count outside [0, 1024] or not an integer is an error naming the key and the bound") {
  const auto errors = [](const std::string& threads) {
    combmap::Diagnostics d;
    const auto spec = combmap::ParsePipelineText("version: 1\nopencv_threads: " + threads +
                                                     "\nnodes:\n  - id: source\n    stage: testing.counter_source\n",
                                                 "threads.yaml", &d);
    return std::make_pair(d.ToString(), spec.opencv_threads);
  };
  CHECK(errors("1").first.empty());
  CHECK(errors("1").second == 1);
  CHECK(errors("0").second == 0);
  for (const char* text : {"-1", "1025", "two"}) {
    INFO(text);
    const auto message = errors(text).first;
    CHECK(message.find("threads.yaml:2:") != std::string::npos);
    CHECK(message.find("opencv_threads: ") != std::string::npos);
    CHECK(message.find("allowed: [0, 1024]") != std::string::npos);
  }
}
