// C++17: the ROS 1 message headers do not compile as C++20.
#include "marker_io.hpp"

#include <geometry_msgs/TransformStamped.h>
#include <ros/master.h>
#include <ros/message_traits.h>
#include <ros/network.h>
#include <ros/ros.h>
#include <ros/topic.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <tf2_msgs/TFMessage.h>
#include <visualization_msgs/MarkerArray.h>

#include <algorithm>
#include <cstdlib>
#include <stdexcept>
#include <thread>

#include "bag_writing.hpp"
#include "ros_node.hpp"

namespace combmap::viewer::ros1 {

namespace {

constexpr const char* kTfStatic = "/tf_static";

ros::Time ToRosTime(double stamp_s) {
  if (!(stamp_s >= 0)) throw std::runtime_error("marker stamps must be >= 0 s, got " + std::to_string(stamp_s));
  return ros::Time(stamp_s);
}
// A bag record time must be at least ros::TIME_MIN (1 ns); the header keeps the exact stamp.
ros::Time RecordTime(const ros::Time& t) { return std::max(t, ros::TIME_MIN); }

visualization_msgs::MarkerArray ToMessage(const RvizMarkerArray& in) {
  visualization_msgs::MarkerArray out;
  out.markers.reserve(in.markers.size());
  const ros::Time stamp = ToRosTime(in.stamp_s);
  for (const RvizMarker& m : in.markers) {
    visualization_msgs::Marker msg;
    msg.header.frame_id = in.frame_id;
    msg.header.stamp = stamp;
    msg.ns = m.ns;
    msg.id = m.id;
    switch (m.shape) {
      case RvizMarker::Shape::kCylinder: msg.type = visualization_msgs::Marker::CYLINDER; break;
      case RvizMarker::Shape::kText: msg.type = visualization_msgs::Marker::TEXT_VIEW_FACING; break;
      case RvizMarker::Shape::kLineList: msg.type = visualization_msgs::Marker::LINE_LIST; break;
      case RvizMarker::Shape::kDeleteAll: msg.type = visualization_msgs::Marker::CUBE; break;
    }
    msg.action = m.shape == RvizMarker::Shape::kDeleteAll ? visualization_msgs::Marker::DELETEALL
                                                           : visualization_msgs::Marker::ADD;
    msg.pose.position.x = m.position_m[0];
    msg.pose.position.y = m.position_m[1];
    msg.pose.position.z = m.position_m[2];
    msg.pose.orientation.w = 1;
    msg.scale.x = m.scale_m[0];
    msg.scale.y = m.scale_m[1];
    msg.scale.z = m.scale_m[2];
    msg.color.r = m.rgba[0];
    msg.color.g = m.rgba[1];
    msg.color.b = m.rgba[2];
    msg.color.a = m.rgba[3];
    msg.text = m.text;
    msg.points.reserve(m.points_m.size());
    for (const auto& p : m.points_m) {
      geometry_msgs::Point q;
      q.x = p[0];
      q.y = p[1];
      q.z = p[2];
      msg.points.push_back(q);
    }
    out.markers.push_back(std::move(msg));
  }
  return out;
}

RvizMarkerArray FromMessage(const visualization_msgs::MarkerArray& in) {
  RvizMarkerArray out;
  for (const auto& msg : in.markers) {
    if (out.frame_id.empty()) {
      out.frame_id = msg.header.frame_id;
      out.stamp_s = msg.header.stamp.toSec();
    }
    RvizMarker m;
    m.ns = msg.ns;
    m.id = msg.id;
    if (msg.action == visualization_msgs::Marker::DELETEALL) m.shape = RvizMarker::Shape::kDeleteAll;
    else if (msg.type == visualization_msgs::Marker::TEXT_VIEW_FACING) m.shape = RvizMarker::Shape::kText;
    else if (msg.type == visualization_msgs::Marker::LINE_LIST) m.shape = RvizMarker::Shape::kLineList;
    else m.shape = RvizMarker::Shape::kCylinder;
    m.position_m = {msg.pose.position.x, msg.pose.position.y, msg.pose.position.z};
    m.scale_m = {msg.scale.x, msg.scale.y, msg.scale.z};
    m.rgba = {msg.color.r, msg.color.g, msg.color.b, msg.color.a};
    m.text = msg.text;
    for (const auto& p : msg.points) m.points_m.push_back({p.x, p.y, p.z});
    out.markers.push_back(std::move(m));
  }
  return out;
}

tf2_msgs::TFMessage ToMessage(double stamp_s, const StaticTransform& t) {
  geometry_msgs::TransformStamped ts;
  ts.header.stamp = ToRosTime(stamp_s);
  ts.header.frame_id = t.parent_frame;
  ts.child_frame_id = t.child_frame;
  ts.transform.translation.x = t.translation_m[0];
  ts.transform.translation.y = t.translation_m[1];
  ts.transform.translation.z = t.translation_m[2];
  ts.transform.rotation.x = t.rotation_xyzw[0];
  ts.transform.rotation.y = t.rotation_xyzw[1];
  ts.transform.rotation.z = t.rotation_xyzw[2];
  ts.transform.rotation.w = t.rotation_xyzw[3];
  tf2_msgs::TFMessage msg;
  msg.transforms.push_back(ts);
  return msg;
}

// The connection header a latched publisher of T would have: `rosbag play` reads "latching".
template <class T>
boost::shared_ptr<ros::M_string> LatchedConnection(const std::string& topic) {
  auto h = boost::make_shared<ros::M_string>();
  (*h)["topic"] = topic;
  (*h)["type"] = ros::message_traits::datatype<T>();
  (*h)["md5sum"] = ros::message_traits::md5sum<T>();
  (*h)["message_definition"] = ros::message_traits::definition<T>();
  (*h)["callerid"] = "/combmap_viewer";
  (*h)["latching"] = "1";
  return h;
}

}  // namespace

bool Available() { return true; }

struct MarkerBagWriter::Impl {
  std::string file;
  rosbag::Bag bag;
  std::map<std::string, boost::shared_ptr<ros::M_string>> connections;
};

MarkerBagWriter::MarkerBagWriter(const std::string& file, Compression compression) : impl_(std::make_unique<Impl>()) {
  impl_->file = file;
  combmap::ros1::OpenBagForWriting(impl_->bag, file, compression);
}

MarkerBagWriter::~MarkerBagWriter() {
  try {
    Close();
  } catch (...) {
    // A destructor must not throw; Close() reports the error when called directly.
  }
}

void MarkerBagWriter::WriteMarkers(const std::string& topic, const RvizMarkerArray& markers) {
  auto& c = impl_->connections[topic];
  if (!c) c = LatchedConnection<visualization_msgs::MarkerArray>(topic);
  const auto msg = ToMessage(markers);
  impl_->bag.write(topic, RecordTime(ToRosTime(markers.stamp_s)), msg, c);
}

void MarkerBagWriter::WriteStaticTransform(double stamp_s, const StaticTransform& transform) {
  auto& c = impl_->connections[kTfStatic];
  if (!c) c = LatchedConnection<tf2_msgs::TFMessage>(kTfStatic);
  impl_->bag.write(kTfStatic, RecordTime(ToRosTime(stamp_s)), ToMessage(stamp_s, transform), c);
}

void MarkerBagWriter::Close() {
  if (impl_ && impl_->bag.isOpen()) impl_->bag.close();
}

MarkerBagContents ReadMarkerBag(const std::string& file, const std::string& topic) {
  rosbag::Bag bag;
  try {
    bag.open(file, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(file + ": not a readable ROS 1 bag: " + e.what());
  }
  MarkerBagContents out;
  rosbag::View markers(bag, rosbag::TopicQuery(topic));
  for (const auto* c : markers.getConnections()) {
    auto it = c->header->find("latching");
    out.arrays_latched = it != c->header->end() && it->second == "1";
  }
  for (const auto& m : markers) {
    auto msg = m.instantiate<visualization_msgs::MarkerArray>();
    if (!msg) throw std::runtime_error(file + ": topic '" + topic + "' has type " + m.getDataType() + ", not visualization_msgs/MarkerArray");
    out.arrays.push_back(FromMessage(*msg));
  }
  rosbag::View tf(bag, rosbag::TopicQuery(kTfStatic));
  for (const auto& m : tf) {
    auto msg = m.instantiate<tf2_msgs::TFMessage>();
    if (!msg) continue;
    for (const auto& t : msg->transforms) {
      StaticTransform s;
      s.parent_frame = t.header.frame_id;
      s.child_frame = t.child_frame_id;
      s.translation_m = {t.transform.translation.x, t.transform.translation.y, t.transform.translation.z};
      s.rotation_xyzw = {t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w};
      out.static_transforms.push_back(s);
    }
  }
  return out;
}

std::string MasterUri(const std::string& uri) { return combmap::ros1::MasterUri(uri); }

bool MasterReachable(const std::string& uri, double timeout_s, std::string* why) {
  return combmap::ros1::MasterReachable(uri, timeout_s, why);
}

struct MarkerPublisher::Impl {
  std::unique_ptr<ros::NodeHandle> node;
  ros::Publisher markers, transforms;
};

MarkerPublisher::MarkerPublisher(const std::string& master_uri, const std::string& topic, const std::string& node_name)
    : impl_(std::make_unique<Impl>()) {
  combmap::ros1::EnsureNode(MasterUri(master_uri), node_name);
  impl_->node = std::make_unique<ros::NodeHandle>();
  impl_->markers = impl_->node->advertise<visualization_msgs::MarkerArray>(topic, 1, /*latch=*/true);
  impl_->transforms = impl_->node->advertise<tf2_msgs::TFMessage>(kTfStatic, 1, /*latch=*/true);
}

MarkerPublisher::~MarkerPublisher() = default;

void MarkerPublisher::Publish(const RvizMarkerArray& markers) { impl_->markers.publish(ToMessage(markers)); }

void MarkerPublisher::PublishStaticTransform(const StaticTransform& transform) {
  impl_->transforms.publish(ToMessage(0, transform));
}

int MarkerPublisher::Subscribers() const { return static_cast<int>(impl_->markers.getNumSubscribers()); }

std::optional<RvizMarkerArray> WaitForMarkerArray(const std::string& master_uri, const std::string& topic,
                                                  double timeout_s) {
  combmap::ros1::EnsureNode(MasterUri(master_uri), "combmap_marker_listener");
  ros::NodeHandle node;
  const auto msg = ros::topic::waitForMessage<visualization_msgs::MarkerArray>(topic, node, ros::Duration(timeout_s));
  if (!msg) return std::nullopt;
  return FromMessage(*msg);
}

}  // namespace combmap::viewer::ros1
