#pragma once
// Chunk compression of the ROS 1 bags combmap writes (gantry.rosbag_recorder, viewer.rviz,
// `combmap gantry to-bag`), spelled "none", "lz4" or "bz2" in YAML and on the command line. No ROS
// type here: the C++20 stages and the C++17 ROS libraries both include it.

#include <array>
#include <stdexcept>
#include <string>
#include <string_view>

namespace combmap {

enum class BagCompression { kNone, kLz4, kBz2 };

inline constexpr std::array<std::string_view, 3> kBagCompressionNames = {"none", "lz4", "bz2"};

// Throws std::invalid_argument naming the value when it is none of kBagCompressionNames.
inline BagCompression ParseBagCompression(std::string_view name) {
  for (std::size_t i = 0; i < kBagCompressionNames.size(); ++i) {
    if (name == kBagCompressionNames[i]) return static_cast<BagCompression>(i);
  }
  throw std::invalid_argument("bag compression '" + std::string(name) + "': expected none, lz4 or bz2");
}

}  // namespace combmap
