#pragma once
// Opening a ROS 1 bag for writing: what the gantry's and the viewer's ROS libraries share (C++17,
// ROS types allowed; only those libraries include this).

#include <rosbag/bag.h>

#include <string>

#include "combmap/bag_compression.hpp"

namespace combmap::ros1 {

// Opens `file` for writing with `compression`; failures throw std::runtime_error naming the file.
void OpenBagForWriting(rosbag::Bag& bag, const std::string& file, BagCompression compression);

}  // namespace combmap::ros1
