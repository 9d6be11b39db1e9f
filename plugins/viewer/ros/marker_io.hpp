#pragma once
// RViz markers through ROS 1, behind a plain C++ interface (no ROS type here; marker_io.cpp,
// which includes the ROS headers, is compiled as C++17, as ROS 1's headers need: cmake/CombmapRos.cmake).
// Bags are written file-level (no master); live publishing needs a reachable ROS master.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "combmap/viewer/rviz_markers.hpp"

#include "combmap/bag_compression.hpp"

namespace combmap::viewer::ros1 {

// False when combmap was built without the ROS 1 packages: writers and publishers then throw.
bool Available();

// visualization_msgs/MarkerArray and a latched tf2_msgs/TFMessage on /tf_static into a bag. Both
// connections are marked latching, so `rosbag play` re-publishes them latched and RViz (or a
// subscriber) that starts late still gets the latest map.
class MarkerBagWriter {
 public:
  using Compression = BagCompression;
  // Creates (truncates) the bag; throws std::runtime_error naming the file.
  MarkerBagWriter(const std::string& file, Compression compression);
  ~MarkerBagWriter();
  MarkerBagWriter(const MarkerBagWriter&) = delete;
  MarkerBagWriter& operator=(const MarkerBagWriter&) = delete;

  void WriteMarkers(const std::string& topic, const RvizMarkerArray& markers);
  void WriteStaticTransform(double stamp_s, const StaticTransform& transform);
  void Close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// What a marker bag holds, read back (tests, and checking a run's output).
struct MarkerBagContents {
  std::vector<RvizMarkerArray> arrays;   // in bag order
  std::vector<StaticTransform> static_transforms;
  bool arrays_latched = false;           // the marker connection's "latching" header
};
MarkerBagContents ReadMarkerBag(const std::string& file, const std::string& topic);

// framework/ros/ros_node.hpp's, here also where combmap is built without ROS (ros_unavailable.cpp):
// the master's URI (`uri`, else $ROS_MASTER_URI, else http://localhost:11311), and whether a
// master answers there within `timeout_s`, `why` saying what failed.
std::string MasterUri(const std::string& uri);
bool MasterReachable(const std::string& uri, double timeout_s, std::string* why);

// A roscpp node publishing the markers (latched) and the hive frame's static transform. roscpp
// allows one node, with one master, per process: a second publisher must name the same master.
class MarkerPublisher {
 public:
  // Throws std::runtime_error when the master is not reachable or this process's node already
  // talks to another master.
  MarkerPublisher(const std::string& master_uri, const std::string& topic, const std::string& node_name);
  ~MarkerPublisher();
  MarkerPublisher(const MarkerPublisher&) = delete;
  MarkerPublisher& operator=(const MarkerPublisher&) = delete;

  void Publish(const RvizMarkerArray& markers);
  void PublishStaticTransform(const StaticTransform& transform);
  // Number of subscribers connected to the marker topic now.
  int Subscribers() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Subscribes to `topic` through the master and returns the first MarkerArray that arrives within
// timeout_s (nullopt if none). Uses this process's node (started on first use).
std::optional<RvizMarkerArray> WaitForMarkerArray(const std::string& master_uri, const std::string& topic,
                                                  double timeout_s);

}  // namespace combmap::viewer::ros1
