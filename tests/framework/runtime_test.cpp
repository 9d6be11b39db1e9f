// The runtime's guarantees: scan order for stateful stages, bounded tiles in flight, joins by
// key, and failures that name stage and key without losing what was written.
#include <doctest/doctest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>

#include "combmap/runtime.hpp"
#include "test_util.hpp"

using combmap::test::ParseValid;
using combmap::test::TestRegistry;

namespace {
// console: where the run's lines go (warnings), else stderr.
combmap::RunSummary Run(const std::string& yaml, const std::filesystem::path& out, std::ostream* console = nullptr) {
  combmap::RunOptions options;
  options.output_dir = out;
  options.quiet = true;
  options.progress = console;
  return combmap::RunPipeline(ParseValid(yaml), TestRegistry(), options);
}

double Metric(const combmap::RunSummary& s, const std::string& node, const std::string& name) {
  const auto* n = s.FindNode(node);
  REQUIRE(n != nullptr);
  auto it = n->metrics.find(name);
  return it == n->metrics.end() ? 0.0 : it->second.value;
}

std::string SummaryText(const std::filesystem::path& dir) {
  std::ifstream in(dir / "run_summary.json");
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::string> Lines(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}
}  // namespace

TEST_CASE("a scan-ordered stage receives every key in scan order under concurrency 2 with random delays") {
  combmap::testing::TempDir dir;
  const auto s = Run(R"(version: 1
max_in_flight: 8
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 3, tiles: 20}}
  - {id: delay, stage: testing.delay, inputs: {tile: source/tile}, concurrency: 2, params: {min_ms: 0, max_ms: 4, seed: 3}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: delay/tile}}
)", dir.path());
  REQUIRE(s.status == "ok");
  CHECK(Metric(s, "record", "messages") == 60);
  CHECK(Metric(s, "record", "out_of_order") == 0);
  CHECK(Metric(s, "record", "boundary_misplaced") == 0);
  std::vector<std::string> expected;
  for (int scan = 0; scan < 3; ++scan) {
    for (int tile = 0; tile < 20; ++tile) expected.push_back(std::to_string(scan) + " " + std::to_string(tile));
    expected.push_back(std::to_string(scan) + " end");
  }
  expected.push_back("end of stream");
  CHECK(Lines(dir.path() / "keys.txt") == expected);
  CHECK(s.FindNode("delay")->calls == 64);  // 60 tiles, 3 ends of scan, 1 end of stream
}

TEST_CASE("peak tiles in flight never exceed max_in_flight with a fast source and a slow sink") {
  combmap::testing::TempDir dir;
  const auto s = Run(R"(version: 1
max_in_flight: 3
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 2, tiles: 40, image_px: 512}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: source/tile}, params: {sleep_ms: 2}}
)", dir.path());
  REQUIRE(s.status == "ok");
  CHECK(s.messages_done == 80);
  CHECK(s.peak_in_flight <= 3);
  CHECK(s.peak_in_flight >= 2);  // the limiter was actually reached
}

TEST_CASE("inputs from two branches are joined by key, never by arrival order") {
  combmap::testing::TempDir dir;
  const auto s = Run(R"(version: 1
max_in_flight: 16
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 2, tiles: 30}}
  - {id: fast, stage: testing.delay, inputs: {tile: source/tile}, concurrency: 2, params: {max_ms: 1, seed: 1}}
  - {id: slow, stage: testing.delay, inputs: {tile: source/tile}, concurrency: 2, params: {max_ms: 4, seed: 2}}
  - {id: join, stage: testing.join_check, inputs: {a: fast/tile, b: slow/tile}, concurrency: 2}
)", dir.path());
  REQUIRE(s.status == "ok");
  CHECK(Metric(s, "join", "joins") == 60);
  CHECK(Metric(s, "join", "mismatched") == 0);
}

TEST_CASE("with max_failed_tiles 0 an exception stops the run, names stage and key, and keeps what sinks wrote") {
  combmap::testing::TempDir dir;
  const auto s = Run(R"(version: 1
max_in_flight: 2
max_failed_tiles: 0
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 5, tiles: 10}}
  - {id: delay, stage: testing.delay, inputs: {tile: source/tile}, params: {throw_scan: 1, throw_tile: 3}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: delay/tile}}
)", dir.path());
  CHECK(s.status == "failed");
  REQUIRE(s.error.has_value());
  CHECK(s.error->node == "delay");
  CHECK(s.error->stage == "testing.delay");
  CHECK(s.error->key == "scan 1 tile 3");
  CHECK(s.error->reason == "deliberate failure for the test");
  CHECK(s.error->ToString() == "stage 'delay' (testing.delay) failed on scan 1 tile 3: deliberate failure for the test");
  // Everything the sink got before the failure is on disk, in key order. With two tiles in
  // flight, tiles 0-1 of scan 1 had left the pipeline before tile 3 entered it; tile 2 may or may
  // not have reached the sink when the run stopped (which, depends on the threads' timing).
  const auto lines = Lines(dir.path() / "keys.txt");
  std::vector<std::string> expected;
  for (int tile = 0; tile < 10; ++tile) expected.push_back(fmt::format("0 {}", tile));
  expected.insert(expected.end(), {"0 end", "1 0", "1 1", "1 2"});
  REQUIRE(lines.size() >= 13);
  REQUIRE(lines.size() <= expected.size());
  CHECK(std::equal(lines.begin(), lines.end(), expected.begin()));
  CHECK(Metric(s, "record", "messages") == static_cast<double>(lines.size()) - 1);  // "0 end" is no message
  CHECK(s.messages_done < 50);
  // The summary records the failure.
  const std::string summary = SummaryText(dir.path());
  CHECK(summary.find("\"status\": \"failed\"") != std::string::npos);
  CHECK(summary.find("deliberate failure for the test") != std::string::npos);
}

TEST_CASE("every run writes its effective configuration and a summary with per-stage counts") {
  combmap::testing::TempDir dir;
  const auto s = Run(R"(version: 1
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 1, tiles: 4}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: source/tile}}
)", dir.path());
  REQUIRE(s.status == "ok");
  CHECK(std::filesystem::exists(dir.path() / "effective_pipeline.yaml"));
  const auto eff = YAML::LoadFile((dir.path() / "effective_pipeline.yaml").string());
  CHECK(eff["nodes"][0]["params"]["tiles"].as<int>() == 4);
  const std::string summary = SummaryText(dir.path());
  CHECK(summary.find("\"status\": \"ok\"") != std::string::npos);
  CHECK(s.FindNode("source")->calls == 6);  // 4 tiles, 1 end of scan, 1 end of stream
  CHECK(s.FindNode("record")->calls == 6);
}

TEST_CASE("a stage's warnings go to the run's console and are counted per node in run_summary.json") {
  combmap::testing::TempDir dir;
  std::ostringstream console;
  const auto s = Run(R"(version: 1
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 2, tiles: 5}}
  - {id: warn, stage: testing.warn, inputs: {tile: source/tile}, params: {every: 2}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: warn/tile}}
)", dir.path(), &console);
  REQUIRE(s.status == "ok");
  CHECK(s.FindNode("warn")->warnings == 6);  // tiles 0, 2, 4 of two scans
  CHECK(s.FindNode("record")->warnings == 0);
  CHECK(console.str().find("warning: warn (testing.warn): tile 2 of scan 1\n") != std::string::npos);
  const auto summary = nlohmann::json::parse(std::ifstream(dir.path() / "run_summary.json"));
  for (const auto& node : summary["nodes"]) CHECK(node["warnings"].get<int>() == (node["id"] == "warn" ? 6 : 0));
}

TEST_CASE("max_in_flight 1 runs one message at a time to the end") {
  combmap::testing::TempDir dir;
  const auto s = Run(R"(version: 1
max_in_flight: 1
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 2, tiles: 7}}
  - {id: delay, stage: testing.delay, inputs: {tile: source/tile}, params: {max_ms: 1}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: delay/tile}}
)", dir.path());
  REQUIRE(s.status == "ok");
  CHECK(s.messages_done == 14);
  CHECK(s.peak_in_flight == 1);
  CHECK(Metric(s, "record", "scans") == 2);
}

TEST_CASE("a stage may emit 0..N packets per input; a key that brings nothing skips its consumer") {
  combmap::testing::TempDir dir;
  const auto s = Run(R"(version: 1
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 1, tiles: 9}}
  - {id: fan, stage: testing.fanout, inputs: {tile: source/tile}, params: {copies: 3, drop_every: 3}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: fan/tile}}
)", dir.path());
  REQUIRE(s.status == "ok");
  // Tiles 0, 3 and 6 bring nothing: the recorder is skipped for them and sees 6 keys of 3 packets.
  CHECK(Metric(s, "record", "messages") == 6);
  CHECK(Metric(s, "record", "packets") == 18);
  CHECK(s.FindNode("record")->skipped == 3);
  CHECK(s.FindNode("fan")->packets_out == 18);
}

TEST_CASE("a stage that throws on one tile has that tile skipped, counted and warned about on the run's console; the run goes on to the end") {
  combmap::testing::TempDir dir;
  std::ostringstream console;
  const auto s = Run(R"(version: 1
max_in_flight: 2
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 3, tiles: 10}}
  - {id: delay, stage: testing.delay, inputs: {tile: source/tile}, params: {throw_scan: 1, throw_tile: 3}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: delay/tile}}
)", dir.path(), &console);
  CHECK(console.str() ==
        "warning: stage 'delay' (testing.delay) failed on scan 1 tile 3: deliberate failure for the test; tile skipped (1 of at most 10)\n");
  CHECK(s.status == "ok");
  CHECK_FALSE(s.error.has_value());
  CHECK(s.tiles_failed == 1);
  REQUIRE(s.failed_tiles.size() == 1);
  CHECK(s.failed_tiles[0].ToString() == "stage 'delay' (testing.delay) failed on scan 1 tile 3: deliberate failure for the test");
  CHECK(s.FindNode("delay")->failed == 1);
  CHECK(s.FindNode("record")->skipped == 1);  // it saw nothing for that key
  CHECK(s.messages_done == 30);
  const auto lines = Lines(dir.path() / "keys.txt");
  CHECK(std::find(lines.begin(), lines.end(), "1 3") == lines.end());
  CHECK(std::find(lines.begin(), lines.end(), "1 4") != lines.end());
  CHECK(lines.back() == "end of stream");
  const std::string summary = SummaryText(dir.path());
  CHECK(summary.find("\"tiles_failed\": 1") != std::string::npos);
  CHECK(summary.find("deliberate failure for the test") != std::string::npos);
}

TEST_CASE("past max_failed_tiles the next failing tile ends the run, naming the limit") {
  combmap::testing::TempDir dir;
  // Three stages each throw on one tile; whichever comes third ends the run.
  const auto s = Run(R"(version: 1
max_failed_tiles: 2
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 4, tiles: 10}}
  - {id: a, stage: testing.delay, inputs: {tile: source/tile}, params: {throw_scan: 0, throw_tile: 2}}
  - {id: b, stage: testing.delay, inputs: {tile: source/tile}, params: {throw_scan: 1, throw_tile: 2}}
  - {id: c, stage: testing.delay, inputs: {tile: source/tile}, params: {throw_scan: 2, throw_tile: 2}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: c/tile}}
)", dir.path());
  CHECK(s.status == "failed");
  REQUIRE(s.error.has_value());
  CHECK(s.error->reason.find("3 tiles failed; the pipeline allows max_failed_tiles = 2") != std::string::npos);
  CHECK(s.tiles_failed == 3);
}

TEST_CASE("run_summary.json splits each stage's time into CPU time and wall time, and counts CPU nowhere twice") {
  combmap::testing::TempDir dir;
  const auto s = Run(R"(version: 1
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 1, tiles: 10}}
  - {id: busy, stage: testing.busy, inputs: {tile: source/tile}, params: {work_ms: 5}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: busy/tile}, params: {sleep_ms: 5}}
)", dir.path());
  REQUIRE(s.status == "ok");
  const auto* busy = s.FindNode("busy");
  const auto* record = s.FindNode("record");
  // A spinning stage's time is CPU time (some of its wall time may go to other processes); a
  // sleeping one's is not: ten 5 ms sleeps take at least 50 ms of wall time and almost no CPU.
  CHECK(busy->cpu_seconds > 0.01);
  CHECK(busy->cpu_seconds <= busy->busy_seconds + 1e-3);
  CHECK(record->busy_seconds >= 0.05);
  CHECK(record->cpu_seconds < 0.5 * record->busy_seconds);
  // Every CPU second is counted once: the stages and the runtime together hold no more than the process spent.
  double stages = 0;
  for (const auto& n : s.nodes) stages += n.cpu_seconds;
  CHECK(s.runtime_cpu_seconds > 0);
  CHECK(stages + s.runtime_cpu_seconds <= s.cpu_seconds + 0.01);
  const auto summary = nlohmann::json::parse(std::ifstream(dir.path() / "run_summary.json"));
  CHECK(summary["cpu_seconds"].get<double>() == doctest::Approx(s.cpu_seconds));
  CHECK(summary["runtime_cpu_seconds"].get<double>() == doctest::Approx(s.runtime_cpu_seconds));
  for (const auto& node : summary["nodes"]) {
    CHECK(node.contains("cpu_seconds"));
    CHECK(node.contains("queue_wait_seconds"));
    CHECK(node.contains("runtime_cpu_seconds"));
  }
}

TEST_CASE("keys that wait at a slow serial stage with their inputs complete are counted as its queue wait") {
  combmap::testing::TempDir dir;
  // The source is instant and lets 4 keys in at once; the sink takes 10 ms a key, one at a time,
  // so the keys behind the first wait their turn (the graph has at least two threads).
  const auto s = Run(R"(version: 1
max_in_flight: 4
nodes:
  - {id: source, stage: testing.counter_source, params: {scans: 1, tiles: 12}}
  - {id: record, stage: testing.order_recorder, inputs: {tile: source/tile}, params: {sleep_ms: 10}}
)", dir.path());
  REQUIRE(s.status == "ok");
  const auto* record = s.FindNode("record");
  CHECK(record->max_queue_wait_seconds >= 0.005);
  CHECK(record->queue_wait_seconds >= record->max_queue_wait_seconds);
  CHECK(record->queue_wait_seconds <= 12 * record->busy_seconds);
}

TEST_CASE("opencv_threads holds for the stages' construction and calls (0: OpenCV's own setting), and OpenCV's setting is restored after the run") {
  const int before = cv::getNumThreads();
  for (const int threads : {1, 3, 0}) {
    CAPTURE(threads);
    const int expected = threads > 0 ? threads : before;
    combmap::testing::TempDir dir;
    const auto s = Run(fmt::format(R"(version: 1
opencv_threads: {}
nodes:
  - {{id: source, stage: testing.counter_source, params: {{scans: 1, tiles: 6}}}}
  - {{id: probe, stage: testing.opencv_threads, inputs: {{tile: source/tile}}, concurrency: 2}}
)", threads), dir.path());
    REQUIRE(s.status == "ok");
    CHECK(Metric(s, "probe", "threads_when_built") == expected);
    CHECK(Metric(s, "probe", "least_threads_in_calls") == expected);
    CHECK(Metric(s, "probe", "most_threads_in_calls") == expected);
    CHECK(cv::getNumThreads() == before);
  }
}
