#pragma once
// Where combmap finds its plugins and models: relative to libcombmap_framework.so itself, so the
// same binaries work in the build tree and installed under any prefix (a .deb, `cmake --install
// --prefix DIR`, a package unpacked anywhere). No build or source path is compiled in.
//   <libdir>/combmap/plugins            every plugin .so (the build tree's build/lib/combmap/plugins)
//   <libdir>/../share/combmap/models    models (in the build tree a link to the source's models/)
//   <libdir>/../share/combmap           pipelines/, config/ (installed only)

#include <filesystem>

#include "combmap/export.hpp"

namespace combmap {

COMBMAP_API std::filesystem::path FrameworkLibraryDir();
COMBMAP_API std::filesystem::path InstalledPluginDir();
COMBMAP_API std::filesystem::path InstalledModelDir();
COMBMAP_API std::filesystem::path InstalledDataDir();

}  // namespace combmap
