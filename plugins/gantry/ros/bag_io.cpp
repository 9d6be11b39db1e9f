// C++17: the ROS 1 message headers do not compile as C++20.
#include "bag_io.hpp"

#include <geometry_msgs/PointStamped.h>
#include <geometry_msgs/PoseStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Header.h>

#include <algorithm>
#include <stdexcept>

#include "bag_writing.hpp"
#include "image_conversion.hpp"

namespace combmap::gantry::bag {

namespace {

constexpr const char* kImage = "sensor_msgs/Image";
constexpr const char* kCompressedImage = "sensor_msgs/CompressedImage";

double StampOf(const ros::Time& header_stamp, const rosbag::MessageInstance& m) {
  return header_stamp.isZero() ? m.getTime().toSec() : header_stamp.toSec();
}

ros::Time ToRosTime(double stamp_s) {
  if (!(stamp_s >= 0)) throw std::runtime_error("bag stamps must be >= 0 s, got " + std::to_string(stamp_s));
  return ros::Time(stamp_s);
}

// A bag record time must be at least ros::TIME_MIN (1 ns); the header keeps the exact stamp.
ros::Time RecordTime(const ros::Time& t) { return std::max(t, ros::TIME_MIN); }

std_msgs::Header HeaderOf(double stamp_s, const std::string& frame_id, std::uint32_t seq = 0) {
  std_msgs::Header h;
  h.seq = seq;
  h.stamp = ToRosTime(stamp_s);
  h.frame_id = frame_id;
  return h;
}

}  // namespace

bool Available() { return true; }

struct BagReader::Impl {
  std::string file;
  mutable rosbag::Bag bag;
  std::unique_ptr<rosbag::View> images;
  rosbag::View::iterator next;
  std::string image_type;
};

BagReader::BagReader(const std::string& file) : impl_(std::make_unique<Impl>()) {
  impl_->file = file;
  try {
    impl_->bag.open(file, rosbag::bagmode::Read);
  } catch (const rosbag::BagUnindexedException& e) {
    throw std::runtime_error(file + ": the bag has no index (" + e.what() +
                             "): its recording was stopped before the bag was closed. `rosbag reindex " + file +
                             "` rebuilds the index (it keeps the original as .orig.bag)");
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(file + ": not a readable ROS 1 bag: " + e.what());
  }
}

BagReader::~BagReader() = default;

std::string BagReader::TopicType(const std::string& topic) const {
  rosbag::View view(impl_->bag, rosbag::TopicQuery(topic));
  for (const auto* c : view.getConnections()) return c->datatype;
  return {};
}

std::vector<std::string> BagReader::Topics() const {
  rosbag::View view(impl_->bag);
  std::vector<std::string> topics;
  for (const auto* c : view.getConnections()) topics.push_back(c->topic);
  std::sort(topics.begin(), topics.end());
  topics.erase(std::unique(topics.begin(), topics.end()), topics.end());
  return topics;
}

std::vector<Position> BagReader::ReadPositions(const std::string& topic) const {
  std::vector<Position> out;
  const std::string type = TopicType(topic);
  if (type.empty()) return out;
  if (type != "geometry_msgs/PoseStamped" && type != "geometry_msgs/PointStamped") {
    throw std::runtime_error(impl_->file + ": topic '" + topic + "' has type " + type +
                             "; positions are read from geometry_msgs/PoseStamped or geometry_msgs/PointStamped");
  }
  rosbag::View view(impl_->bag, rosbag::TopicQuery(topic));
  for (const auto& m : view) {
    if (auto pose = m.instantiate<geometry_msgs::PoseStamped>()) {
      out.push_back({StampOf(pose->header.stamp, m), pose->pose.position.x, pose->pose.position.y, pose->pose.position.z});
    } else if (auto point = m.instantiate<geometry_msgs::PointStamped>()) {
      out.push_back({StampOf(point->header.stamp, m), point->point.x, point->point.y, point->point.z});
    }
  }
  return out;
}

std::vector<Marker> BagReader::ReadMarkers(const std::string& topic) const {
  std::vector<Marker> out;
  rosbag::View view(impl_->bag, rosbag::TopicQuery(topic));
  for (const auto& m : view) {
    if (auto header = m.instantiate<std_msgs::Header>()) {
      out.push_back({StampOf(header->stamp, m), header->seq});
    } else {
      out.push_back({m.getTime().toSec(), std::nullopt});
    }
  }
  return out;
}

std::optional<Calibration> BagReader::ReadCameraInfo(const std::string& topic) const {
  rosbag::View view(impl_->bag, rosbag::TopicQuery(topic));
  for (const auto& m : view) {
    auto info = m.instantiate<sensor_msgs::CameraInfo>();
    if (!info) {
      throw std::runtime_error(impl_->file + ": topic '" + topic + "' has type " + m.getDataType() +
                               ", not sensor_msgs/CameraInfo");
    }
    Calibration c;
    c.width = static_cast<int>(info->width);
    c.height = static_cast<int>(info->height);
    c.distortion_model = info->distortion_model;
    c.K.assign(info->K.begin(), info->K.end());
    c.D = info->D;
    return c;
  }
  return std::nullopt;
}

std::vector<double> BagReader::ReadImageStamps(const std::string& topic) const {
  std::vector<double> out;
  rosbag::View view(impl_->bag, rosbag::TopicQuery(topic));
  for (const auto& m : view) {
    if (auto img = m.instantiate<sensor_msgs::CompressedImage>()) {
      out.push_back(StampOf(img->header.stamp, m));
    } else if (auto raw = m.instantiate<sensor_msgs::Image>()) {
      out.push_back(StampOf(raw->header.stamp, m));
    } else {
      throw std::runtime_error(impl_->file + ": topic '" + topic + "' has type " + m.getDataType() + "; images are " +
                               kImage + " or " + kCompressedImage);
    }
  }
  return out;
}

void BagReader::OpenImages(const std::string& topic) {
  impl_->images = std::make_unique<rosbag::View>(impl_->bag, rosbag::TopicQuery(topic));
  impl_->next = impl_->images->begin();
}

bool BagReader::NextImage(cv::Mat* mono, double* stamp_s, std::string* error) {
  if (!impl_->images) throw std::logic_error("BagReader::NextImage before OpenImages");
  if (impl_->next == impl_->images->end()) return false;
  const rosbag::MessageInstance& m = *impl_->next;
  error->clear();
  *mono = cv::Mat();
  if (auto img = m.instantiate<sensor_msgs::CompressedImage>()) {
    *stamp_s = StampOf(img->header.stamp, m);
    *mono = ros1::MonoFromRos(*img, error);
  } else if (auto raw = m.instantiate<sensor_msgs::Image>()) {
    *stamp_s = StampOf(raw->header.stamp, m);
    *mono = ros1::MonoFromRos(*raw, error);
  } else {
    *stamp_s = m.getTime().toSec();
    *error = "message of type " + m.getDataType() + " is not an image";
  }
  ++impl_->next;
  return true;
}

struct BagWriter::Impl {
  std::string file;
  rosbag::Bag bag;
};

BagWriter::BagWriter(const std::string& file, Compression compression) : impl_(std::make_unique<Impl>()) {
  impl_->file = file;
  combmap::ros1::OpenBagForWriting(impl_->bag, file, compression);
}

BagWriter::~BagWriter() {
  try {
    Close();
  } catch (...) {
    // A destructor must not throw; Close() reports the error when called directly.
  }
}

void BagWriter::WriteImage(const std::string& topic, double stamp_s, const cv::Mat& mono, const std::string& frame_id) {
  if (mono.type() != CV_8UC1) throw std::runtime_error("WriteImage: the image must be CV_8UC1 (mono8)");
  const sensor_msgs::Image img = ros1::RosFromMono(mono, HeaderOf(stamp_s, frame_id));
  impl_->bag.write(topic, RecordTime(img.header.stamp), img);
}

void BagWriter::WriteCompressedImage(const std::string& topic, double stamp_s, const std::vector<std::uint8_t>& data,
                                     const std::string& format, const std::string& frame_id) {
  sensor_msgs::CompressedImage img;
  img.header = HeaderOf(stamp_s, frame_id);
  img.format = format;
  img.data = data;
  impl_->bag.write(topic, RecordTime(img.header.stamp), img);
}

void BagWriter::WritePose(const std::string& topic, double stamp_s, double x, double y, double z,
                          const std::string& frame_id) {
  geometry_msgs::PoseStamped pose;
  pose.header = HeaderOf(stamp_s, frame_id);
  pose.pose.position.x = x;
  pose.pose.position.y = y;
  pose.pose.position.z = z;
  pose.pose.orientation.w = 1;
  impl_->bag.write(topic, RecordTime(pose.header.stamp), pose);
}

void BagWriter::WritePoint(const std::string& topic, double stamp_s, double x, double y, double z,
                           const std::string& frame_id) {
  geometry_msgs::PointStamped point;
  point.header = HeaderOf(stamp_s, frame_id);
  point.point.x = x;
  point.point.y = y;
  point.point.z = z;
  impl_->bag.write(topic, RecordTime(point.header.stamp), point);
}

void BagWriter::WriteHeader(const std::string& topic, double stamp_s, std::uint32_t seq, const std::string& frame_id) {
  const std_msgs::Header h = HeaderOf(stamp_s, frame_id, seq);
  impl_->bag.write(topic, RecordTime(h.stamp), h);
}

void BagWriter::WriteCameraInfo(const std::string& topic, double stamp_s, const Calibration& c,
                                const std::string& frame_id) {
  if (c.K.size() != 9) throw std::runtime_error("WriteCameraInfo: K needs 9 values");
  sensor_msgs::CameraInfo info;
  info.header = HeaderOf(stamp_s, frame_id);
  info.width = static_cast<std::uint32_t>(c.width);
  info.height = static_cast<std::uint32_t>(c.height);
  info.distortion_model = c.distortion_model.empty() ? "plumb_bob" : c.distortion_model;
  std::copy(c.K.begin(), c.K.end(), info.K.begin());
  info.D = c.D;
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) info.P[static_cast<std::size_t>(i * 4 + j)] = c.K[static_cast<std::size_t>(i * 3 + j)];
  impl_->bag.write(topic, RecordTime(info.header.stamp), info);
}

void BagWriter::Close() {
  if (impl_ && impl_->bag.isOpen()) impl_->bag.close();
}

}  // namespace combmap::gantry::bag
