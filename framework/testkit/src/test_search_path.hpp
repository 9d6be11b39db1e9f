#pragma once
// The plugin search path of the testkit's stages: the build's plugin directory, COMBMAP_PLUGIN_PATH,
// the extra directories a test names, and the test-only "testing" plugin.

#include <filesystem>
#include <vector>

namespace combmap::testing {

std::vector<std::filesystem::path> TestSearchPath(std::vector<std::filesystem::path> extra_plugin_dirs);

}  // namespace combmap::testing
