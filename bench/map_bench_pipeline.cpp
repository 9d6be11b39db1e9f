#include "map_bench_pipeline.hpp"

#include <algorithm>
#include <cstdint>
#include <set>
#include <stdexcept>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "combmap/recording/manifest.hpp"

namespace combmap::bench {

namespace fs = std::filesystem;

PipelineSpec WeekPipeline(const fs::path& file, int scans, int initial, const std::vector<std::string>& sets,
                          Diagnostics* diagnostics) {
  auto spec = ParsePipelineFile(file, diagnostics);
  std::erase_if(spec.nodes, [](const NodeSpec& n) { return n.id == "pictures" || n.id == "rviz" || n.id == "score"; });
  ApplyOverride(&spec, fmt::format("gantry.max_scans={}", scans), diagnostics);
  if (initial >= 0) ApplyOverride(&spec, fmt::format("map.initial_scans={}", initial), diagnostics);
  for (const auto& s : sets) ApplyOverride(&spec, s, diagnostics);
  return spec;
}

fs::path RecordedManifest(const fs::path& recording) { return recording / "recording" / "manifest.csv"; }

PipelineSpec RecordPipeline(PipelineSpec week, const std::string& image_format) {
  std::erase_if(week.nodes, [](const NodeSpec& n) { return n.id != "gantry"; });
  week.variants.clear();  // they name the nodes just dropped
  NodeSpec record;
  record.id = "record";
  record.stage = "gantry.record_folder";
  record.inputs["tile"] = PortRef{"gantry", "tile", {}};
  YAML::Node params(YAML::NodeType::Map);
  params["folder"] = "recording";  // RecordedManifest's
  params["image_format"] = image_format;
  record.params.push_back({params, "combmap_bench_map --record"});
  week.nodes.push_back(record);
  return week;
}

PipelineSpec ReplayPipeline(PipelineSpec week, const fs::path& recording) {
  NodeSpec* gantry = week.FindNode("gantry");
  if (!gantry) throw std::invalid_argument("ReplayPipeline: the pipeline has no gantry node to replace");
  gantry->stage = "gantry.folder";
  gantry->params.clear();  // the simulator's (max_scans, seed, ...): the recording fixed them
  YAML::Node params(YAML::NodeType::Map);
  params["manifest"] = fs::absolute(RecordedManifest(recording)).string();
  // A tile that cannot be read must fail the benchmark, not shorten the scan it is timed on.
  params["strict"] = true;
  gantry->params.push_back({params, "combmap_bench_map --replay"});
  return week;
}

int RecordedScans(const fs::path& recording) {
  const fs::path manifest = RecordedManifest(recording);
  std::set<std::int64_t> scans;
  for (const auto& line : recording::ReadManifest(manifest)) {
    // A row the replay could not read would fail it (strict) after minutes: refuse it now.
    if (!line.row) throw std::runtime_error(fmt::format("{}:{}: {}", manifest.string(), line.line, line.error));
    scans.insert(line.row->scan_id);
  }
  return static_cast<int>(scans.size());
}

}  // namespace combmap::bench
