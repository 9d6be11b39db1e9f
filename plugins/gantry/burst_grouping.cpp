#include "burst_grouping.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace combmap::gantry {

imaging::BurstFusion BurstFuseOptions::fusion() const {
  const auto f = imaging::ParseBurstFusion(burst_fuse);
  if (!f) throw std::invalid_argument(fmt::format("burst_fuse = '{}' must be one of first, sharpest, median, consensus", burst_fuse));
  return *f;
}

bool BurstOptions::IsValid(std::string* error) const {
  if (!grouped() && fuse.burst_fuse != "first") {
    *error = fmt::format("burst_fuse = {} needs burst_group_by: position (with burst_group_by = none every image is its own tile)",
                         fuse.burst_fuse);
    return false;
  }
  if (!grouped() && burst_min_frames > 1) {
    *error = fmt::format("burst_min_frames = {} needs burst_group_by: position", burst_min_frames);
    return false;
  }
  return true;
}

bool BurstOptions::SameStop(const Eigen::Vector2d& first_mm, const Eigen::Vector2d& frame_mm) const {
  return (frame_mm - first_mm).norm() <= burst_max_position_delta_mm;
}

void StopBurst::Add(cv::Mat frame, std::string where) {
  if (frames_.empty()) {
    first_where_ = std::move(where);
  } else if (frame.size() != frames_.front().size()) {
    throw std::runtime_error(fmt::format(
        "{}: the frame is {} x {} px but the first frame of its stop ({}) is {} x {} px; a burst's frames must agree "
        "(is burst_max_position_delta_mm too large, or are two cameras in one recording?)",
        where, frame.cols, frame.rows, first_where_, frames_.front().cols, frames_.front().rows));
  }
  frames_.push_back(std::move(frame));
}

cv::Mat StopBurst::Fuse(imaging::BurstFusion fusion) {
  cv::Mat image = imaging::FuseBurst(frames_, fusion).image;
  frames_.clear();
  first_where_.clear();
  return image;
}

}  // namespace combmap::gantry
