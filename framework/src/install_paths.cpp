#include "combmap/install_paths.hpp"

#include <boost/dll/runtime_symbol_info.hpp>

namespace combmap {

std::filesystem::path FrameworkLibraryDir() {
  // The directory of the shared object this line is compiled into: libcombmap_framework.so.
  static const std::filesystem::path dir = std::filesystem::path(boost::dll::this_line_location().parent_path().string());
  return dir;
}

std::filesystem::path InstalledPluginDir() { return FrameworkLibraryDir() / "combmap" / "plugins"; }

std::filesystem::path InstalledDataDir() { return (FrameworkLibraryDir().parent_path() / "share" / "combmap").lexically_normal(); }

std::filesystem::path InstalledModelDir() { return InstalledDataDir() / "models"; }

}  // namespace combmap
