#pragma once
// What the sources that read the Unix clock share (gantry.rosbag, gantry.ros_live: ROS stamps;
// gantry.live: the wall clock): time_days counts days from the pipeline's season epoch
// (StageContext::season_epoch_unix_s), never from 1970.

#include <fmt/format.h>

#include <string>

#include "combmap/season_time.hpp"
#include "combmap/stage.hpp"

namespace combmap::gantry {

// A season is at most a year: a time outside [0, kSeasonDays] days from the epoch means the
// pipeline names the wrong season_epoch, or none (then time_days is ~20400, days since 1970).
inline constexpr double kSeasonDays = 366;

class SeasonDays {
 public:
  explicit SeasonDays(double epoch_unix_s) : epoch_unix_s_(epoch_unix_s) {}

  // Unix seconds as days since the epoch. The first time outside the season is warned about,
  // once, naming the epoch and the key to set.
  double Of(double unix_s, const StageContext& context) {
    const double days = UnixSecondsToSeasonDays(unix_s, epoch_unix_s_);
    if (!warned_ && !(days >= 0 && days <= kSeasonDays)) {
      warned_ = true;
      context.Warn(fmt::format("time {} is {:.1f} days from the season's epoch {}: set the pipeline's season_epoch to "
                               "the start of this season (ISO-8601 UTC, e.g. season_epoch: 2026-05-01T00:00:00Z)",
                               FormatIsoUtc(unix_s), days, FormatIsoUtc(epoch_unix_s_)));
    }
    return days;
  }

 private:
  double epoch_unix_s_;
  bool warned_ = false;
};

}  // namespace combmap::gantry
