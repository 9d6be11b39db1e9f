#pragma once
// The pipelines combmap_bench_map runs (bench/map_bench.cpp): pipelines/week.yaml without its
// output sinks, as it is (tiles rendered by gantry.sim), its simulator's tiles recorded to a
// folder once, or the same pipeline replaying such a recording through gantry.folder — tiles
// read and decoded from image files as from a camera archive, the heavy case of issue 21
// (re-processing an archive with a new model), where no renderer runs.
//
//   auto week = WeekPipeline(COMBMAP_SOURCE_DIR "/pipelines/week.yaml", 4, 1, {}, &d);
//   RunPipeline(RecordPipeline(week, "png"), ..., {.output_dir = "/data/rec"});  // once
//   RunPipeline(ReplayPipeline(week, "/data/rec"), ...);                       // as often as wanted
//
// A recording folder is the record run's output directory: its effective_pipeline.yaml says which
// world and scans were recorded, recording/ holds manifest.csv and the images.

#include <filesystem>
#include <string>
#include <vector>

#include "combmap/diagnostics.hpp"
#include "combmap/pipeline.hpp"

namespace combmap::bench {

// `file` (pipelines/week.yaml) without its pictures, RViz and scoring nodes, stopped after
// `scans` scans; `initial` < 0 keeps the pipeline's map.initial_scans; `sets` are --set overrides.
PipelineSpec WeekPipeline(const std::filesystem::path& file, int scans, int initial, const std::vector<std::string>& sets,
                          Diagnostics* diagnostics);

// The manifest of a recording folder.
std::filesystem::path RecordedManifest(const std::filesystem::path& recording);

// The simulator's node of `week` alone, its tiles written by gantry.record_folder into the run's
// output directory's recording/ (manifest.csv and one image a tile, `image_format` png or jpg).
PipelineSpec RecordPipeline(PipelineSpec week, const std::string& image_format);

// `week` with its gantry node replaced by gantry.folder reading RecordedManifest(recording); every
// other node as it was.
PipelineSpec ReplayPipeline(PipelineSpec week, const std::filesystem::path& recording);

// The distinct scans of RecordedManifest(recording). Throws std::runtime_error naming the file
// (and line) when it cannot be read, its header lacks a column or a row does not parse.
int RecordedScans(const std::filesystem::path& recording);

}  // namespace combmap::bench
