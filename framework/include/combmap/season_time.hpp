#pragma once
// Time in combmap is days since the season's epoch (`time_days`, docs/method.md §1); a pipeline
// names that epoch (`season_epoch: 2026-05-01T00:00:00Z`, default the Unix epoch). Every output
// that carries a time also carries it as ISO-8601 UTC, made here.

#include <cstdint>
#include <string>

#include "combmap/export.hpp"

namespace combmap {

// "2026-05-01", "2026-05-01T06:00:00Z", "2026-05-01T06:00:00.25Z" or with an offset
// ("+02:00") -> seconds since 1970-01-01T00:00:00Z. Throws std::invalid_argument naming the text.
COMBMAP_API double ParseIsoUtc(const std::string& text);

// A season's epoch (`season_epoch:`, `--epoch`): ParseIsoUtc's text, from 1970-01-01 (ROS time
// cannot be earlier) to before 2100-01-01. Throws std::invalid_argument naming the text and the bound.
COMBMAP_API double ParseSeasonEpoch(const std::string& text);

// Seconds since the Unix epoch -> "2026-05-01T06:00:00.000Z" (milliseconds, rounded); "" for a
// time outside the years 0001-9999 or not a number (an absurd time_days), which has no such form.
COMBMAP_API std::string FormatIsoUtc(double unix_seconds);

// A season time (days since the epoch) as ISO-8601 UTC, and back to the Unix clock ROS uses.
inline double SeasonDaysToUnixSeconds(double time_days, double epoch_unix_s) { return epoch_unix_s + time_days * 86400.0; }
inline double UnixSecondsToSeasonDays(double unix_s, double epoch_unix_s) { return (unix_s - epoch_unix_s) / 86400.0; }
inline std::string SeasonTimeUtc(double time_days, double epoch_unix_s) {
  return FormatIsoUtc(SeasonDaysToUnixSeconds(time_days, epoch_unix_s));
}

}  // namespace combmap
