// A plugin built for another plugin ABI version: the registry must refuse it by version.
#include <boost/dll/alias.hpp>

#include "combmap/plugin.hpp"

namespace {
const combmap::PluginDescriptor kDescriptor{combmap::kPluginAbiVersion + 41, combmap::kPluginLayoutFingerprint,
                                            "bad_abi", "0.0", 0, nullptr};
}
BOOST_DLL_ALIAS(kDescriptor, combmap_plugin_descriptor)
