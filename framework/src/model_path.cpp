#include "combmap/model_path.hpp"

#include "combmap/install_paths.hpp"

#include <fmt/format.h>

#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

namespace combmap {

std::filesystem::path ResolveModelPath(const std::filesystem::path& base_dir, const std::filesystem::path& model) {
  namespace fs = std::filesystem;
  if (model.empty()) throw std::runtime_error("model path is empty");
  if (model.is_absolute()) {
    if (!fs::exists(model)) throw std::runtime_error(fmt::format("model file '{}' does not exist", model.string()));
    return model;
  }
  std::vector<fs::path> tried;
  auto found = [&](const fs::path& dir) {
    tried.push_back(dir / model);
    return fs::is_regular_file(tried.back());
  };
  if (!base_dir.empty() && found(base_dir)) return tried.back();
  if (const char* env = std::getenv("COMBMAP_MODEL_PATH")) {
    std::string dirs = env;
    std::size_t start = 0;
    while (start <= dirs.size()) {
      const std::size_t end = std::min(dirs.find(':', start), dirs.size());
      if (end > start && found(dirs.substr(start, end - start))) return tried.back();
      start = end + 1;
    }
  }
  if (found(InstalledModelDir())) return tried.back();
  std::string list;
  for (const auto& t : tried) list += "\n  " + t.string();
  throw std::runtime_error(fmt::format("model '{}' not found; looked in:{}", model.string(), list));
}

std::filesystem::path ResolveModelPath(const StageContext& context, const std::filesystem::path& model) {
  return ResolveModelPath(context.pipeline_dir, model);
}

}  // namespace combmap
