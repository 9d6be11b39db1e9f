#include "recording_camera.hpp"

#include <fmt/format.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace combmap::gantry {

bool UndistortOptions::IsValid(std::string* error) const {
  const auto& k = camera_matrix;
  if (k.size() == 9 && (!(k[0] > 0) || !(k[4] > 0) || k[6] != 0 || k[7] != 0 || k[8] != 1)) {
    *error = fmt::format("camera_matrix = [{}] must have fx > 0, fy > 0 and last row 0 0 1", fmt::join(k, ", "));
    return false;
  }
  return true;
}

Undistorter::Undistorter(const std::vector<double>& camera_matrix, const std::vector<double>& distortion_coeffs)
    : K_(cv::Mat(camera_matrix, true).reshape(1, 3)), D_(cv::Mat(distortion_coeffs, true).reshape(1, 1)) {}

cv::Mat Undistorter::Apply(const cv::Mat& image) {
  if (image.size() != size_) {
    size_ = image.size();
    cv::initUndistortRectifyMap(K_, D_, cv::Mat(), K_, size_, CV_16SC2, map1_, map2_);
  }
  cv::Mat out;
  cv::remap(image, out, map1_, map2_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

}  // namespace combmap::gantry
