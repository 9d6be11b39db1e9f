// C++17: the ROS 1 message headers do not compile as C++20.
#include "topic_io.hpp"

#include <geometry_msgs/PoseStamped.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Header.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <vector>

#include "ros_node.hpp"
#include "image_conversion.hpp"

namespace combmap::gantry::topics {

namespace {

// A message whose header stamp is zero is timed by its arrival (as a bag times it by its record).
double StampOf(const ros::Time& header_stamp) {
  return header_stamp.isZero() ? ros::Time::now().toSec() : header_stamp.toSec();
}

}  // namespace

// Callbacks run on the subscriber's own spinner thread, so messages are converted and kept
// however slowly the pipeline pulls them: roscpp's queue never fills and drops nothing.
struct TopicSubscriber::Impl {
  std::string master_uri;
  std::unique_ptr<ros::CallbackQueue> queue = std::make_unique<ros::CallbackQueue>();
  std::unique_ptr<ros::NodeHandle> node;
  ros::Subscriber image, position, scan_start;
  std::unique_ptr<ros::AsyncSpinner> spinner;
  std::mutex mutex;
  std::condition_variable arrived;
  Received received;

  template <class Message>
  void OnImage(const boost::shared_ptr<const Message>& msg) {
    ReceivedImage r;
    r.stamp_s = StampOf(msg->header.stamp);
    r.mono = ros1::MonoFromRos(*msg, &r.error);
    Keep([&](Received& all) { all.images.push_back(std::move(r)); });
  }
  void OnPose(const geometry_msgs::PoseStamped::ConstPtr& msg) {
    const auto& p = msg->pose.position;
    const bag::Position r{StampOf(msg->header.stamp), p.x, p.y, p.z};
    Keep([&](Received& all) { all.positions.push_back(r); });
  }
  void OnScanStart(const std_msgs::Header::ConstPtr& msg) {
    const bag::Marker r{StampOf(msg->stamp), msg->seq};
    Keep([&](Received& all) { all.scan_starts.push_back(r); });
  }
  template <class F>
  void Keep(F add) {
    {
      std::lock_guard lock(mutex);
      add(received);
    }
    arrived.notify_all();
  }
};

TopicSubscriber::TopicSubscriber(const std::string& master_uri, const TopicNames& names, int queue_size)
    : impl_(std::make_unique<Impl>()) {
  impl_->master_uri = combmap::ros1::MasterUri(master_uri);
  combmap::ros1::EnsureNode(impl_->master_uri, "combmap_gantry");
  impl_->node = std::make_unique<ros::NodeHandle>();
  impl_->node->setCallbackQueue(impl_->queue.get());
  Impl* impl = impl_.get();
  const auto hints = ros::TransportHints().tcpNoDelay();
  if (names.compressed) {
    impl_->image = impl_->node->subscribe<sensor_msgs::CompressedImage>(
        names.image, queue_size, [impl](const sensor_msgs::CompressedImage::ConstPtr& m) { impl->OnImage(m); },
        ros::VoidConstPtr(), hints);
  } else {
    impl_->image = impl_->node->subscribe<sensor_msgs::Image>(
        names.image, queue_size, [impl](const sensor_msgs::Image::ConstPtr& m) { impl->OnImage(m); },
        ros::VoidConstPtr(), hints);
  }
  impl_->position = impl_->node->subscribe<geometry_msgs::PoseStamped>(
      names.position, queue_size, [impl](const geometry_msgs::PoseStamped::ConstPtr& m) { impl->OnPose(m); },
      ros::VoidConstPtr(), hints);
  if (!names.scan_start.empty()) {
    impl_->scan_start = impl_->node->subscribe<std_msgs::Header>(
        names.scan_start, queue_size, [impl](const std_msgs::Header::ConstPtr& m) { impl->OnScanStart(m); },
        ros::VoidConstPtr(), hints);
  }
  impl_->spinner = std::make_unique<ros::AsyncSpinner>(1, impl_->queue.get());
  impl_->spinner->start();
}

TopicSubscriber::~TopicSubscriber() {
  impl_->image.shutdown();
  impl_->position.shutdown();
  impl_->scan_start.shutdown();
  impl_->spinner->stop();
  impl_->queue->disable();
  impl_->queue->clear();
  // roscpp's network threads can still hold the queue for a message in flight (a publisher keeps
  // sending after we unsubscribe): it stays, disabled and empty, for the life of the process.
  static std::mutex retired_mutex;
  static std::vector<std::unique_ptr<ros::CallbackQueue>> retired;
  std::lock_guard lock(retired_mutex);
  retired.push_back(std::move(impl_->queue));
}

Received TopicSubscriber::Take(double timeout_s) {
  std::unique_lock lock(impl_->mutex);
  impl_->arrived.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return !impl_->received.empty(); });
  Received out = std::move(impl_->received);
  impl_->received = Received();
  return out;
}

const std::string& TopicSubscriber::master_uri() const { return impl_->master_uri; }

}  // namespace combmap::gantry::topics
