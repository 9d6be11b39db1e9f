#pragma once
// sensor_msgs images <-> 8-bit grayscale through cv_bridge, for bags (bag_io.cpp) and live topics
// (topic_io.cpp) alike. C++17 with ROS types: only the gantry's ros/ sources include it.

#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <opencv2/core.hpp>
#include <string>

namespace combmap::gantry::ros1 {

// Any encoding cv_bridge converts to mono8 (mono8, 8UC1, rgb8, bgr8, rgba8, bgra8, mono16, ...).
// An image that cannot be converted comes back empty with `error` saying why.
cv::Mat MonoFromRos(const sensor_msgs::Image& image, std::string* error);
// Any format OpenCV decodes (image_transport's "mono8; png compressed", jpeg, ...).
cv::Mat MonoFromRos(const sensor_msgs::CompressedImage& image, std::string* error);
// A CV_8UC1 image as a mono8 sensor_msgs/Image with `header`.
sensor_msgs::Image RosFromMono(const cv::Mat& mono, const std_msgs::Header& header);

}  // namespace combmap::gantry::ros1
