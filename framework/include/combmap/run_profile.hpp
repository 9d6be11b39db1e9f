#pragma once
// Where a run's time went, from its summary (run_summary.json): each stage's share of the
// process's CPU time, the runtime's own share (gates, routing, packet copies, tokens, the
// limiter) and what neither holds (the TBB scheduler between tasks, threads a stage starts,
// setup). `combmap profile PIPELINE` and combmap_bench_map print it; docs/performance.md reads it.
//
//   const combmap::RunSummary summary = combmap::RunPipeline(spec, registry, options);
//   std::cout << combmap::FormatRunProfile(summary);

#include <string>

#include "combmap/runtime.hpp"

namespace combmap {

struct RunProfile {
  double stages_cpu_seconds = 0;      // every node's cpu_seconds (the source's Next included)
  double runtime_cpu_seconds = 0;     // RunSummary::runtime_cpu_seconds
  double unattributed_cpu_seconds = 0;  // the process's CPU minus both (never below 0)
  double Share(double cpu_seconds, const RunSummary& summary) const;  // of the process's CPU, in %
};

RunProfile ProfileOf(const RunSummary& summary);

// A table: one row per node (calls, wall busy, CPU, share of the process's CPU, queue wait, the
// longest wait), then the stages together, the runtime and the rest.
std::string FormatRunProfile(const RunSummary& summary);

}  // namespace combmap
