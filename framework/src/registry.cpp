#include "combmap/registry.hpp"

#include "combmap/install_paths.hpp"
#include "combmap/plugin_info.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <boost/dll/import.hpp>
#include <boost/dll/shared_library.hpp>
#include <cstdlib>
#include <mutex>
#include <set>

namespace combmap {

namespace fs = std::filesystem;

struct PluginRegistry::Library {
  boost::dll::shared_library library;
  boost::shared_ptr<const PluginDescriptor> descriptor;
  fs::path file;
};

std::vector<fs::path> PluginRegistry::DefaultSearchPath() {
  std::vector<fs::path> path{InstalledPluginDir()};
  if (const char* env = std::getenv("COMBMAP_PLUGIN_PATH")) {
    std::string_view rest(env);
    while (!rest.empty()) {
      const auto colon = rest.find(':');
      const auto part = rest.substr(0, colon);
      if (!part.empty()) path.emplace_back(std::string(part));
      if (colon == std::string_view::npos) break;
      rest.remove_prefix(colon + 1);
    }
  }
  return path;
}

PluginRegistry::PluginRegistry(std::vector<fs::path> search_path) : search_path_(std::move(search_path)) {
  std::set<std::string> seen_names;
  for (const auto& dir : search_path_) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) continue;
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const auto name = entry.path().filename().string();
      if (name.rfind("combmap_plugin_", 0) == 0 && entry.path().extension() == ".so") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& file : files) {
      // An earlier directory's plugin of the same name shadows this one (a user's build
      // overriding the installed one).
      if (!seen_names.insert(file.filename().string()).second) continue;
      LoadFile(file);
    }
  }
}

PluginRegistry::~PluginRegistry() = default;

namespace {
// Plugins stay loaded until the process ends. Stages hold their library too, but values a plugin
// made (a packet, a YAML node whose memory a plugin touched) can outlive any registry, and their
// code must still be there when they are destroyed. This also makes a second registry cheap.
std::mutex g_loaded_mutex;
std::map<fs::path, std::shared_ptr<PluginRegistry::Library>>& LoadedLibraries() {
  static auto* loaded = new std::map<fs::path, std::shared_ptr<PluginRegistry::Library>>();
  return *loaded;
}
}  // namespace

void PluginRegistry::LoadFile(const fs::path& file) {
  std::lock_guard loaded_lock(g_loaded_mutex);
  const fs::path key = fs::weakly_canonical(file);
  if (auto it = LoadedLibraries().find(key); it != LoadedLibraries().end()) {
    AddStages(it->second);
    return;
  }
  auto lib = std::make_shared<Library>();
  lib->file = file;
  try {
    lib->library.load(file.string(), boost::dll::load_mode::rtld_now);
  } catch (const std::exception& e) {
    throw PluginError(PluginError::Kind::kLoadFailed, fmt::format("cannot load plugin {}: {}", file.string(), e.what()));
  }
  if (!lib->library.has(kPluginDescriptorSymbol)) {
    throw PluginError(PluginError::Kind::kNotACombmapPlugin,
                      fmt::format("{} is not a combmap plugin: it exports no '{}' (a plugin ends with COMBMAP_PLUGIN(...))",
                                  file.string(), kPluginDescriptorSymbol));
  }
  lib->descriptor = boost::dll::import_alias<const PluginDescriptor>(lib->library, kPluginDescriptorSymbol);
  const auto* d = lib->descriptor.get();
  if (d->abi_version != kPluginAbiVersion) {
    throw PluginError(PluginError::Kind::kAbiMismatch,
                      fmt::format("plugin {} was built for plugin ABI version {}, but this combmap uses version {}: "
                                  "rebuild the plugin against this combmap",
                                  file.string(), d->abi_version, kPluginAbiVersion));
  }
  if (d->layout_fingerprint != kPluginLayoutFingerprint) {
    throw PluginError(PluginError::Kind::kAbiMismatch,
                      fmt::format("plugin {} was built against other combmap headers (type layout fingerprint {:#x}, "
                                  "this combmap {:#x}) under the same ABI version {}: rebuild the plugin against this combmap",
                                  file.string(), d->layout_fingerprint, kPluginLayoutFingerprint, kPluginAbiVersion));
  }
  LoadedLibraries()[key] = lib;
  AddStages(lib);
}

void PluginRegistry::AddStages(const std::shared_ptr<Library>& lib) {
  const auto& file = lib->file;
  const auto* d = lib->descriptor.get();
  for (std::size_t i = 0; i < d->stage_count; ++i) {
    const StageFactory* factory = &d->stages[i];
    StageContract contract = factory->contract();
    const std::string name = contract.info.name;
    if (auto it = stages_.find(name); it != stages_.end()) {
      throw PluginError(PluginError::Kind::kDuplicateStage,
                        fmt::format("stage '{}' is defined by two plugins: {} and {}; remove one or take one off "
                                    "the plugin path",
                                    name, it->second.library->file.string(), file.string()));
    }
    stages_.emplace(name, Entry{factory, std::move(contract), lib});
  }
  libraries_.push_back(std::move(lib));
}

const StageFactory* PluginRegistry::Find(const std::string& stage_name) const {
  auto it = stages_.find(stage_name);
  return it == stages_.end() ? nullptr : it->second.factory;
}

const StageFactory& PluginRegistry::Get(const std::string& stage_name) const {
  if (const auto* f = Find(stage_name)) return *f;
  const auto guess = ClosestMatch(stage_name, StageNames());
  throw PluginError(PluginError::Kind::kNotFound,
                    fmt::format("no plugin provides stage '{}'{} (searched: {}); add a plugin directory with "
                                "COMBMAP_PLUGIN_PATH or the pipeline's plugin_path",
                                stage_name, guess.empty() ? "" : "; did you mean '" + guess + "'?", SearchPathText()));
}

const StageContract& PluginRegistry::ContractOf(const std::string& stage_name) const {
  Get(stage_name);
  return stages_.at(stage_name).contract;
}

fs::path PluginRegistry::PluginFileOf(const std::string& stage_name) const {
  Get(stage_name);
  return stages_.at(stage_name).library->file;
}

std::vector<std::string> PluginRegistry::StageNames() const {
  std::vector<std::string> names;
  for (const auto& [name, entry] : stages_) names.push_back(name);
  return names;
}

std::string PluginRegistry::SearchPathText() const {
  std::vector<std::string> parts;
  for (const auto& d : search_path_) {
    std::error_code ec;
    parts.push_back(d.string() + (fs::is_directory(d, ec) ? "" : " (missing)"));
  }
  return parts.empty() ? "no directories" : fmt::format("{}", fmt::join(parts, ", "));
}

StageHandle PluginRegistry::Create(const std::string& stage_name, const std::vector<ParamSource>& params,
                                   const StageContext& context) const {
  const auto& factory = Get(stage_name);
  const auto& entry = stages_.at(stage_name);
  std::unique_ptr<StageBase> stage;
  try {
    stage = factory.create(params, context);
  } catch (const ValidationError&) {
    throw;
  } catch (const std::exception& e) {
    throw PluginError(PluginError::Kind::kFactoryThrew,
                      fmt::format("node '{}': stage '{}' (plugin {}) could not be created: {}", context.node_id,
                                  stage_name, entry.library->file.string(), e.what()));
  }
  // The deleter holds the library: it stays loaded while the stage lives.
  auto library = entry.library;
  return StageHandle(stage.release(), [library](StageBase* s) { delete s; });
}

PluginInfo PluginOf(const PluginRegistry& registry, const std::string& stage_name) {
  PluginInfo info;
  info.file = registry.PluginFileOf(stage_name);
  std::shared_ptr<PluginRegistry::Library> lib;
  {
    std::lock_guard loaded_lock(g_loaded_mutex);
    lib = LoadedLibraries().at(fs::weakly_canonical(info.file));
  }
  const PluginDescriptor& d = *lib->descriptor;
  info.name = d.plugin_name ? d.plugin_name : "";
  info.version = d.plugin_version ? d.plugin_version : "";
  info.abi_version = d.abi_version;
  for (std::size_t i = 0; i < d.stage_count; ++i) info.stages.push_back(d.stages[i].contract().info.name);
  return info;
}

std::vector<PluginInfo> PluginsOf(const PluginRegistry& registry) {
  std::map<fs::path, PluginInfo> by_file;
  for (const auto& stage : registry.StageNames()) {
    const fs::path file = registry.PluginFileOf(stage);
    if (!by_file.count(file)) by_file.emplace(file, PluginOf(registry, stage));
  }
  std::vector<PluginInfo> plugins;
  for (auto& [file, info] : by_file) plugins.push_back(std::move(info));
  return plugins;
}

}  // namespace combmap
