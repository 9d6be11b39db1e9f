#pragma once
// Live ROS 1 topics behind a plain C++ interface (no ROS type here; topic_io.cpp, which includes
// the ROS headers, is C++17: cmake/CombmapRos.cmake). Subscribes through this process's node
// (combmap/ros_node.hpp) to a camera topic, a pose topic and, optionally, a scan-start topic;
// every message received is kept, in arrival order, until Take() hands it over. Times are
// header stamps, seconds since the Unix epoch.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "bag_io.hpp"

namespace combmap::gantry::topics {

struct ReceivedImage {
  double stamp_s = 0;
  cv::Mat mono;       // 8-bit grayscale; empty when the message could not be converted
  std::string error;  // why, when mono is empty
};

// What arrived since the last Take(), each topic in its order of arrival.
struct Received {
  std::vector<ReceivedImage> images;
  std::vector<bag::Position> positions;
  std::vector<bag::Marker> scan_starts;
  bool empty() const { return images.empty() && positions.empty() && scan_starts.empty(); }
};

struct TopicNames {
  std::string image;             // sensor_msgs/Image or sensor_msgs/CompressedImage
  bool compressed = false;       // which of the two
  std::string position;          // geometry_msgs/PoseStamped
  std::string scan_start;        // std_msgs/Header (its seq is the scan id); empty: none
};

class TopicSubscriber {
 public:
  // Starts (or joins) this process's node on the master and subscribes. An empty master_uri is
  // $ROS_MASTER_URI, else http://localhost:11311. Throws std::runtime_error when the master does
  // not answer or this process's node talks to another master.
  TopicSubscriber(const std::string& master_uri, const TopicNames& names, int queue_size);
  ~TopicSubscriber();
  TopicSubscriber(const TopicSubscriber&) = delete;
  TopicSubscriber& operator=(const TopicSubscriber&) = delete;

  // Waits up to timeout_s for a message, then hands over everything received so far.
  Received Take(double timeout_s);
  const std::string& master_uri() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace combmap::gantry::topics
