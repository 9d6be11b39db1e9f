#pragma once
// Finds, loads and checks plugins. Every file named combmap_plugin_*.so in the search path is
// loaded (bound now, Boost.DLL import_alias) and kept loaded for the registry's lifetime; every
// stage made from it holds its library, so none is unloaded while anything it made lives.
//
// Search path, in order: the build's plugin directory, COMBMAP_PLUGIN_PATH (':'-separated), then
// a pipeline's plugin_path. A plugin of the same file name found again later in the path is
// shadowed by the first; two different files providing one stage is an error.

#include <filesystem>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "combmap/export.hpp"
#include "combmap/plugin.hpp"

namespace combmap {

class COMBMAP_API PluginError : public std::runtime_error {
 public:
  enum class Kind { kNotFound, kLoadFailed, kNotACombmapPlugin, kAbiMismatch, kDuplicateStage, kFactoryThrew };
  PluginError(Kind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

using StageHandle = std::shared_ptr<StageBase>;

class COMBMAP_API PluginRegistry {
 public:
  struct Library;  // a loaded .so; kept loaded until the process ends

  // The build's plugin directory followed by COMBMAP_PLUGIN_PATH.
  static std::vector<std::filesystem::path> DefaultSearchPath();

  // Loads every plugin in `search_path` (missing directories are skipped, and listed by
  // SearchPathText). Throws PluginError.
  explicit PluginRegistry(std::vector<std::filesystem::path> search_path = DefaultSearchPath());
  ~PluginRegistry();
  PluginRegistry(const PluginRegistry&) = delete;
  PluginRegistry& operator=(const PluginRegistry&) = delete;

  const StageFactory* Find(const std::string& stage_name) const;
  // Throws PluginError(kNotFound) naming the directories searched and the closest stage name.
  const StageFactory& Get(const std::string& stage_name) const;
  const StageContract& ContractOf(const std::string& stage_name) const;
  std::filesystem::path PluginFileOf(const std::string& stage_name) const;
  std::vector<std::string> StageNames() const;  // sorted
  const std::vector<std::filesystem::path>& search_path() const { return search_path_; }
  std::string SearchPathText() const;  // "dirA, dirB (missing)"

  // Makes a stage; a throwing constructor becomes PluginError(kFactoryThrew) naming stage, node
  // and plugin file. Bad parameters stay ValidationError.
  StageHandle Create(const std::string& stage_name, const std::vector<ParamSource>& params,
                     const StageContext& context) const;

 private:
  struct Entry {
    const StageFactory* factory;
    StageContract contract;
    std::shared_ptr<Library> library;
  };
  void LoadFile(const std::filesystem::path& file);
  void AddStages(const std::shared_ptr<Library>& library);

  std::vector<std::filesystem::path> search_path_;
  std::vector<std::shared_ptr<Library>> libraries_;
  std::map<std::string, Entry> stages_;
};

}  // namespace combmap
