#include "combmap/imaging/cell_crop.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace combmap::imaging {

cv::Mat CropSquare(const cv::Mat& image, const Eigen::Vector2d& centre_px, double side_px, int out_px) {
  const int s = std::max(1, static_cast<int>(std::lround(side_px)));
  const int x0 = static_cast<int>(std::lround(centre_px.x() - s / 2.0));
  const int y0 = static_cast<int>(std::lround(centre_px.y() - s / 2.0));
  cv::Mat patch(s, s, CV_8U, cv::Scalar(0));
  const cv::Rect inside = cv::Rect(x0, y0, s, s) & cv::Rect(0, 0, image.cols, image.rows);
  if (inside.area() > 0) image(inside).copyTo(patch(cv::Rect(inside.x - x0, inside.y - y0, inside.width, inside.height)));
  cv::Mat out;
  cv::resize(patch, out, cv::Size(out_px, out_px), 0, 0, s > out_px ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

}  // namespace combmap::imaging
