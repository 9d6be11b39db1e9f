#include "bag_writing.hpp"

#include <stdexcept>

namespace combmap::ros1 {

void OpenBagForWriting(rosbag::Bag& bag, const std::string& file, BagCompression compression) {
  try {
    bag.open(file, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(file + ": cannot create the bag: " + e.what());
  }
  bag.setCompression(compression == BagCompression::kLz4   ? rosbag::compression::LZ4
                     : compression == BagCompression::kBz2 ? rosbag::compression::BZ2
                                                           : rosbag::compression::Uncompressed);
}

}  // namespace combmap::ros1
