#pragma once
// What a loaded plugin says about itself (its COMBMAP_PLUGIN line): name, version, the ABI
// version it was built for, its stages. `combmap inspect` shows it.
//
//   for (const combmap::PluginInfo& p : combmap::PluginsOf(registry)) std::cout << p.name << " " << p.version;

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "combmap/export.hpp"
#include "combmap/registry.hpp"

namespace combmap {

struct PluginInfo {
  std::filesystem::path file;
  std::string name;
  std::string version;
  std::uint32_t abi_version = 0;
  std::vector<std::string> stages;
};

// The plugin that provides `stage_name`; PluginError (kNotFound) when none does.
COMBMAP_API PluginInfo PluginOf(const PluginRegistry& registry, const std::string& stage_name);
// Every plugin that provides a stage in `registry`, by file name.
COMBMAP_API std::vector<PluginInfo> PluginsOf(const PluginRegistry& registry);

}  // namespace combmap
