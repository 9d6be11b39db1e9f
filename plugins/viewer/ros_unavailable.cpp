// Stands in for ros/marker_io.cpp when combmap is built without the ROS 1 packages: viewer.rviz
// still loads, and making one says why it cannot work.
#ifndef COMBMAP_VIEWER_HAVE_ROS

#include <stdexcept>

#include "ros/marker_io.hpp"

namespace combmap::viewer::ros1 {

namespace {
[[noreturn]] void Unavailable() {
  throw std::runtime_error(
      "combmap was built without ROS 1 support for RViz markers (install librosbag-storage-dev, "
      "libvisualization-msgs-dev, libtf2-msgs-dev and libroscpp-dev, then re-run cmake)");
}
}  // namespace

bool Available() { return false; }

struct MarkerBagWriter::Impl {};
MarkerBagWriter::MarkerBagWriter(const std::string&, Compression) { Unavailable(); }
MarkerBagWriter::~MarkerBagWriter() = default;
void MarkerBagWriter::WriteMarkers(const std::string&, const RvizMarkerArray&) { Unavailable(); }
void MarkerBagWriter::WriteStaticTransform(double, const StaticTransform&) { Unavailable(); }
void MarkerBagWriter::Close() {}

MarkerBagContents ReadMarkerBag(const std::string&, const std::string&) { Unavailable(); }
std::string MasterUri(const std::string& uri) { return uri; }
bool MasterReachable(const std::string&, double, std::string* why) {
  *why = "combmap was built without roscpp";
  return false;
}

struct MarkerPublisher::Impl {};
MarkerPublisher::MarkerPublisher(const std::string&, const std::string&, const std::string&) { Unavailable(); }
MarkerPublisher::~MarkerPublisher() = default;
void MarkerPublisher::Publish(const RvizMarkerArray&) { Unavailable(); }
void MarkerPublisher::PublishStaticTransform(const StaticTransform&) { Unavailable(); }
int MarkerPublisher::Subscribers() const { return 0; }

std::optional<RvizMarkerArray> WaitForMarkerArray(const std::string&, const std::string&, double) { Unavailable(); }

}  // namespace combmap::viewer::ros1

#endif  // COMBMAP_VIEWER_HAVE_ROS
