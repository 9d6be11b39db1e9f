#pragma once
// A pipeline as written in YAML, and its validation.
//
//   version: 1
//   plugin_path: [../build/plugins]   # optional, relative to this file
//   max_in_flight: 8                  # tiles in the graph at once
//   max_failed_tiles: 10              # tiles a stage may fail on (skipped) before the run stops
//   opencv_threads: 1                 # threads of OpenCV's own parallel loops (0: OpenCV's default)
//   nodes:
//     - id: gantry
//       stage: gantry.sim
//       params: {season_days: 2}
//     - id: detect
//       stage: detect_cht.hough
//       inputs: {tile: gantry/tile}
//       concurrency: 2
//   variants:                          # alternatives for a node, for `combmap compare`
//     detect:
//       yolo: {stage: detect_yolo.onnx, params: {confidence_threshold: 0.4}}
//
// Parsing and validation collect every error with file:line:column before anything runs.

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "combmap/diagnostics.hpp"
#include "combmap/plugin.hpp"

namespace combmap {

class PluginRegistry;

struct PortRef {
  std::string node;
  std::string port;
  SourceLocation where;
};

struct NodeSpec {
  std::string id;
  std::string stage;
  std::vector<ParamSource> params;  // the file's map, then each --set
  std::map<std::string, PortRef> inputs;
  std::map<std::string, SourceLocation> input_locations;  // of the input port names
  int concurrency = 1;
  std::string variant;  // the variant in use, empty for the node as written
  std::string written_stage;  // the stage as written, once a variant replaced it
  SourceLocation where, stage_where, concurrency_where;
};

struct VariantSpec {
  std::string node_id;
  std::string name;
  std::string stage;
  YAML::Node params;
  int concurrency = 0;  // 0: keep the node's
  SourceLocation where;
};

struct PipelineSpec {
  std::filesystem::path file;  // where it was read from ("" for text)
  int version = 1;
  std::vector<std::filesystem::path> plugin_path;  // resolved against the file's directory
  int max_in_flight = 8;
  // The season's epoch (`season_epoch:`, ISO-8601 UTC): every time_days counts from it, and
  // outputs print times as epoch + time_days (season_time.hpp). Default: the Unix epoch.
  std::string season_epoch = "1970-01-01T00:00:00Z";
  double season_epoch_unix_s = 0;
  // Tiles a stage may throw on, each skipped and counted, before the next one ends the run
  // (docs/runtime.md, "Bad tiles"); 0: the first one does.
  int max_failed_tiles = 10;
  // Threads of OpenCV's parallel loops (cv::setNumThreads) for the run, restored after it: one
  // process-wide setting, as OpenCV has no per-thread one. 0 leaves OpenCV's default (one per
  // core); 1 runs each OpenCV call on the stage's own thread, where the stages' concurrency
  // already keeps the cores busy (docs/performance.md, "OpenCV's threads").
  int opencv_threads = 0;
  std::vector<NodeSpec> nodes;
  std::vector<VariantSpec> variants;

  const NodeSpec* FindNode(const std::string& id) const;
  NodeSpec* FindNode(const std::string& id);
  std::filesystem::path directory() const;
};

inline constexpr int kPipelineVersion = 1;

// Structure, keys and types of the file; stages and ports are checked by ValidatePipeline.
PipelineSpec ParsePipelineFile(const std::filesystem::path& file, Diagnostics* diagnostics);
PipelineSpec ParsePipelineText(const std::string& yaml, const std::string& file_label, Diagnostics* diagnostics);

// `--set node.param=value`: the value is YAML ("3", "clahe", "[1, 2]").
void ApplyOverride(PipelineSpec* spec, const std::string& assignment, Diagnostics* diagnostics);
// Replaces each node that has a variant of this name by that variant.
void ApplyVariant(PipelineSpec* spec, const std::string& variant, Diagnostics* diagnostics);
std::vector<std::string> VariantNames(const PipelineSpec& spec);

// Stages, parameters, ports, types, producers, cycles, concurrency: every error at once.
void ValidatePipeline(const PipelineSpec& spec, const PluginRegistry& registry, Diagnostics* diagnostics);

// Node ids in an order where every producer comes before its consumers. Precondition: valid.
std::vector<std::string> TopologicalOrder(const PipelineSpec& spec);

// The pipeline with every parameter's effective value: what a run actually used.
YAML::Node EffectivePipeline(const PipelineSpec& spec, const PluginRegistry& registry);

}  // namespace combmap
