#pragma once
// Checks on a whole YAML document that yaml-cpp does not make.

#include <yaml-cpp/yaml.h>

#include <string>

#include "combmap/diagnostics.hpp"

namespace combmap {

// A key that appears twice in one map, anywhere in `node`: an error naming both lines. (yaml-cpp
// keeps both entries and a lookup finds the first, so `seed: 11, seed: -5` would run with 11.)
void CheckDuplicateKeys(const YAML::Node& node, const std::string& file, Diagnostics* diagnostics);

}  // namespace combmap
