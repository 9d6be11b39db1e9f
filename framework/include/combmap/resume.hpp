#pragma once
// The checks `combmap run --resume` makes before it touches a run (docs/runtime.md, "Resume"):
// the pipeline it is given against the one the run was started with.

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <string>
#include <vector>

#include "combmap/export.hpp"

namespace combmap {

// One key whose value differs between the pipeline a run was started with and the one given to
// resume it: "gantry.seed", "map.stage", "map.inputs.tile", "nodes.extra" (a node added or
// removed).
struct PipelineDifference {
  std::string key;
  std::string saved;  // as YAML, "(absent)" when not there
  std::string now;
  bool changes_results = true;  // false for concurrency, max_in_flight, max_failed_tiles, opencv_threads, description, plugin_path
};

// Compares two effective pipelines (EffectivePipeline / effective_pipeline.yaml) key by key.
COMBMAP_API std::vector<PipelineDifference> ComparePipelines(const YAML::Node& saved, const YAML::Node& now);

// A test hook for deterministic kill points (docs/runtime.md, "Resume"): with
// COMBMAP_TEST_KILL_AT=<scan>.<tile> the process SIGKILLs itself, as a crash there would, when the
// source emits that tile. Unset, it does nothing.
COMBMAP_API void KillIfTestKey(std::int64_t scan_id, std::int64_t tile);
// The same for a named point: "close" is after the end of the stream, before the stages close.
COMBMAP_API void KillIfTestPoint(const std::string& point);

}  // namespace combmap
