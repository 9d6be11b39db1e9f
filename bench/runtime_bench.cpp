// Runtime benchmark: what the flow graph costs per message, and what concurrency buys.
//   1. A 5-stage chain of 10 ms CPU-bound stages, one message at a time (max_in_flight 1, so no
//      pipelining hides the cost), against calling the same five stages directly.
//   2. The same chain of empty stages: the absolute cost per message, one at a time and pipelined.
//   3. One 10 ms CPU-bound stage at concurrency 1 and 2 (2 cores): the throughput ratio.
// Prints figures; asserts nothing (the machine is shared: read ratios measured in one run).

#include <fmt/format.h>

#include <chrono>

#include "combmap/runtime.hpp"
#include "combmap/testing/stage_runner.hpp"

namespace {

using Clock = std::chrono::steady_clock;

combmap::PluginRegistry& Registry() {
  static combmap::PluginRegistry r({combmap::testing::TestPluginDir("testing")});
  return r;
}

std::string Chain(int messages, double work_ms, int in_flight) {
  std::string y = fmt::format("version: 1\nmax_in_flight: {}\nnodes:\n  - {{id: s, stage: testing.counter_source, params: {{scans: 1, tiles: {}}}}}\n",
                              in_flight, messages);
  std::string prev = "s";
  for (int i = 0; i < 5; ++i) {
    y += fmt::format("  - {{id: b{}, stage: testing.busy, inputs: {{tile: {}/tile}}, params: {{work_ms: {}}}}}\n", i, prev, work_ms);
    prev = fmt::format("b{}", i);
  }
  return y;
}

double RunSeconds(const std::string& yaml) {
  combmap::Diagnostics d;
  auto spec = combmap::ParsePipelineText(yaml, "bench.yaml", &d);
  d.ThrowIfAny("bench pipeline");
  combmap::RunOptions o;
  o.quiet = true;
  o.write_files = false;
  o.output_dir = std::filesystem::temp_directory_path() / "combmap-bench";
  const auto s = combmap::RunPipeline(spec, Registry(), o);
  if (s.status != "ok") throw std::runtime_error("bench run failed");
  return s.wall_seconds;
}

double DirectSeconds(int messages, double work_ms) {
  std::vector<std::unique_ptr<combmap::testing::StageRunner>> stages;
  for (int i = 0; i < 5; ++i)
    stages.push_back(std::make_unique<combmap::testing::StageRunner>("testing.busy", fmt::format("{{work_ms: {}}}", work_ms)));
  const auto start = Clock::now();
  for (int m = 0; m < messages; ++m) {
    combmap::Tile t;
    t.tile_index = m;
    combmap::Packet p = combmap::Packet::Make(t);
    for (auto& s : stages) p = s->Process(t.key(), {{"tile", p}}).by_port["tile"][0];
  }
  return std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace

int main() {
  const int n = 100;
  const double graph = RunSeconds(Chain(n, 10, 1));
  const double direct = DirectSeconds(n, 10);
  fmt::print("5-stage chain, 10 ms stages, {} messages one at a time\n", n);
  fmt::print("  direct calls     {:8.2f} ms/message\n", 1e3 * direct / n);
  fmt::print("  flow graph       {:8.2f} ms/message\n", 1e3 * graph / n);
  fmt::print("  overhead         {:8.2f} %  (goal < 2 %)\n", 100.0 * (graph - direct) / direct);

  const int m = 5000;
  const double empty_serial = RunSeconds(Chain(m, 0, 1));
  const double empty_direct = DirectSeconds(m, 0);
  const double empty_pipelined = RunSeconds(Chain(m, 0, 64));
  fmt::print("5-stage chain, empty stages, {} messages\n", m);
  fmt::print("  direct calls     {:8.2f} us/message\n", 1e6 * empty_direct / m);
  fmt::print("  one at a time    {:8.2f} us/message  (runtime cost {:.2f} us; goal < 20 us)\n", 1e6 * empty_serial / m,
             1e6 * (empty_serial - empty_direct) / m);
  fmt::print("  64 in flight     {:8.2f} us/message\n", 1e6 * empty_pipelined / m);

  auto one_stage = [&](int concurrency) {
    return RunSeconds(fmt::format(
        "version: 1\nmax_in_flight: 16\nnodes:\n  - {{id: s, stage: testing.counter_source, params: {{scans: 1, tiles: {}}}}}\n"
        "  - {{id: b, stage: testing.busy, inputs: {{tile: s/tile}}, concurrency: {}, params: {{work_ms: 10}}}}\n",
        200, concurrency));
  };
  const double c1 = one_stage(1);
  const double c2 = one_stage(2);
  fmt::print("CPU-bound 10 ms stage, 200 messages\n");
  fmt::print("  concurrency 1    {:8.1f} messages/s\n", 200 / c1);
  fmt::print("  concurrency 2    {:8.1f} messages/s\n", 200 / c2);
  fmt::print("  speed-up         {:8.2f} x  (goal >= 1.8 x on 2 cores)\n", c1 / c2);
}
