// C++17: the ROS 1 message headers do not compile as C++20.
#include "image_conversion.hpp"

#include <sensor_msgs/image_encodings.h>

#include "combmap/image_file.hpp"

namespace combmap::gantry::ros1 {

namespace enc = sensor_msgs::image_encodings;

cv::Mat MonoFromRos(const sensor_msgs::Image& image, std::string* error) {
  // cv_bridge wraps the buffer as height x step bytes: refuse a message that is shorter.
  if (image.data.size() < static_cast<std::size_t>(image.step) * image.height) {
    *error = "image data is shorter than height x step";
    return {};
  }
  try {
    // 8UC1 names no colour model for cv_bridge to convert from; it is 8-bit grey already.
    const auto converted = image.encoding == enc::TYPE_8UC1 ? cv_bridge::toCvCopy(image) : cv_bridge::toCvCopy(image, enc::MONO8);
    return converted->image;
  } catch (const cv_bridge::Exception& e) {
    *error = "image encoding '" + image.encoding + "' cannot be converted to mono8: " + e.what();
  } catch (const cv::Exception& e) {
    *error = "image encoding '" + image.encoding + "' cannot be converted to mono8: " + e.what();
  }
  return {};
}

// Decoded by the framework as image files are (image_file.hpp): cv_bridge's imdecode fills a
// truncated or byte-corrupted JPEG with grey and says nothing.
cv::Mat MonoFromRos(const sensor_msgs::CompressedImage& image, std::string* error) {
  try {
    return DecodeGrayImage(image.data, "compressed image");
  } catch (const ImageFileError& e) {
    *error = "compressed image (format '" + image.format + "') " + e.reason();
  }
  return {};
}

sensor_msgs::Image RosFromMono(const cv::Mat& mono, const std_msgs::Header& header) {
  sensor_msgs::Image image;
  cv_bridge::CvImage(header, enc::MONO8, mono).toImageMsg(image);
  return image;
}

}  // namespace combmap::gantry::ros1
