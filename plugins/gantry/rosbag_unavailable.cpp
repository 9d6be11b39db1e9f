// Stands in for ros/bag_io.cpp when combmap is built without the ROS 1 packages
// (COMBMAP_HAVE_ROS off): the bag stages still load, and making one says why it cannot work.
#ifndef COMBMAP_GANTRY_HAVE_ROS

#include <stdexcept>

#include "ros/bag_io.hpp"
#include "ros/topic_io.hpp"

namespace combmap::gantry::bag {

namespace {
[[noreturn]] void Unavailable() {
  throw std::runtime_error(
      "combmap was built without ROS 1 bag support (install librosbag-storage-dev, libsensor-msgs-dev, "
      "libgeometry-msgs-dev, libstd-msgs-dev and libcv-bridge-dev, then re-run cmake)");
}
}  // namespace

bool Available() { return false; }

struct BagReader::Impl {};
BagReader::BagReader(const std::string&) { Unavailable(); }
BagReader::~BagReader() = default;
std::string BagReader::TopicType(const std::string&) const { Unavailable(); }
std::vector<std::string> BagReader::Topics() const { Unavailable(); }
std::vector<Position> BagReader::ReadPositions(const std::string&) const { Unavailable(); }
std::vector<Marker> BagReader::ReadMarkers(const std::string&) const { Unavailable(); }
std::optional<Calibration> BagReader::ReadCameraInfo(const std::string&) const { Unavailable(); }
std::vector<double> BagReader::ReadImageStamps(const std::string&) const { Unavailable(); }
void BagReader::OpenImages(const std::string&) { Unavailable(); }
bool BagReader::NextImage(cv::Mat*, double*, std::string*) { Unavailable(); }

struct BagWriter::Impl {};
BagWriter::BagWriter(const std::string&, Compression) { Unavailable(); }
BagWriter::~BagWriter() = default;
void BagWriter::WriteImage(const std::string&, double, const cv::Mat&, const std::string&) { Unavailable(); }
void BagWriter::WriteCompressedImage(const std::string&, double, const std::vector<std::uint8_t>&, const std::string&,
                                     const std::string&) { Unavailable(); }
void BagWriter::WritePose(const std::string&, double, double, double, double, const std::string&) { Unavailable(); }
void BagWriter::WritePoint(const std::string&, double, double, double, double, const std::string&) { Unavailable(); }
void BagWriter::WriteHeader(const std::string&, double, std::uint32_t, const std::string&) { Unavailable(); }
void BagWriter::WriteCameraInfo(const std::string&, double, const Calibration&, const std::string&) { Unavailable(); }
void BagWriter::Close() {}

}  // namespace combmap::gantry::bag

namespace combmap::gantry::topics {

struct TopicSubscriber::Impl {};
TopicSubscriber::TopicSubscriber(const std::string&, const TopicNames&, int) { bag::Unavailable(); }
TopicSubscriber::~TopicSubscriber() = default;
Received TopicSubscriber::Take(double) { return {}; }
const std::string& TopicSubscriber::master_uri() const {
  static const std::string none;
  return none;
}

}  // namespace combmap::gantry::topics

#endif  // COMBMAP_GANTRY_HAVE_ROS
