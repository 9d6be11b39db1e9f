// A plugin with this combmap's ABI version but built against other headers (its type layout
// fingerprint differs): the registry must refuse it by fingerprint.
#include <boost/dll/alias.hpp>

#include "combmap/plugin.hpp"

namespace {
const combmap::PluginDescriptor kDescriptor{combmap::kPluginAbiVersion, combmap::kPluginLayoutFingerprint ^ 1,
                                            "bad_layout", "0.0", 0, nullptr};
}
BOOST_DLL_ALIAS(kDescriptor, combmap_plugin_descriptor)
