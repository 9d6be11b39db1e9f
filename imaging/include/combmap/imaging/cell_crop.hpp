#pragma once
// The square crop around a cell that the classifier and the descriptor net see, the same one the
// dataset export writes, so that a net at run time gets what it was trained on.
//
//   cv::Mat crop = combmap::imaging::CropSquare(tile.image, cell.centre_px, 10.6 / tile.scale_mm_per_px, 128);

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace combmap::imaging {

// The square of side_px (rounded, at least 1) around centre_px, black outside the image, resized
// to out_px x out_px: area interpolation when shrinking, linear when enlarging. 8-bit grey in and out.
cv::Mat CropSquare(const cv::Mat& image, const Eigen::Vector2d& centre_px, double side_px, int out_px);

}  // namespace combmap::imaging
