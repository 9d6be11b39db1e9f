#pragma once
// This process's ROS 1 node, shared by every plugin that talks to a master (the viewer publishes
// markers, the gantry subscribes to a camera): roscpp allows one node, with one master, per
// process. No ROS type here, so C++20 code may include it; ros_node.cpp is C++17.

#include <string>

namespace combmap::ros1 {

// The master's URI: `uri` if not empty, else $ROS_MASTER_URI, else http://localhost:11311.
std::string MasterUri(const std::string& uri);
// Whether a ROS master answers at `uri` within `timeout_s` (an XML-RPC getPid); `why` says what
// failed. Touches no roscpp state, so it can be asked before deciding to start a node.
bool MasterReachable(const std::string& uri, double timeout_s, std::string* why);
// Starts this process's node on the master at `uri` (an anonymous name from `node_name`), or
// checks that the node already running talks to that master. Throws std::runtime_error when the
// master does not answer or the node talks to another one.
void EnsureNode(const std::string& uri, const std::string& node_name);

}  // namespace combmap::ros1
