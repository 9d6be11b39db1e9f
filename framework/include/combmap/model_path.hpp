#pragma once
// Where a stage finds the model file its YAML names (`model: cell_classifier.onnx`).

#include <filesystem>

#include "combmap/export.hpp"
#include "combmap/stage.hpp"

namespace combmap {

// An absolute path is taken as is. A relative one is looked up, in order, under the pipeline's
// directory, each directory of $COMBMAP_MODEL_PATH (':'-separated), and the models/ folder of
// the source tree combmap was built from. Throws std::runtime_error listing every place tried.
COMBMAP_API std::filesystem::path ResolveModelPath(const StageContext& context, const std::filesystem::path& model);

// The same search without a stage (command-line tools): relative to `base_dir` first.
COMBMAP_API std::filesystem::path ResolveModelPath(const std::filesystem::path& base_dir,
                                                   const std::filesystem::path& model);

}  // namespace combmap
