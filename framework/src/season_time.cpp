#include "combmap/season_time.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <regex>
#include <stdexcept>

namespace combmap {

double ParseIsoUtc(const std::string& text) {
  using namespace std::chrono;
  static const std::regex pattern(
      R"((\d{4})-(\d{2})-(\d{2})(?:[T ](\d{2}):(\d{2})(?::(\d{2})(\.\d+)?)?(Z|[+-]\d{2}:?\d{2})?)?)");
  std::smatch m;
  if (!std::regex_match(text, m, pattern)) {
    throw std::invalid_argument(fmt::format("'{}' is not an ISO-8601 time (e.g. 2026-05-01 or 2026-05-01T06:00:00Z)", text));
  }
  const year_month_day date{year{std::stoi(m[1])}, month{static_cast<unsigned>(std::stoi(m[2]))},
                            day{static_cast<unsigned>(std::stoi(m[3]))}};
  if (!date.ok()) throw std::invalid_argument(fmt::format("'{}': no such date", text));
  const int hours = m[4].matched ? std::stoi(m[4]) : 0, minutes = m[5].matched ? std::stoi(m[5]) : 0;
  const int seconds = m[6].matched ? std::stoi(m[6]) : 0;
  if (hours > 23 || minutes > 59 || seconds > 60) throw std::invalid_argument(fmt::format("'{}': no such time of day", text));
  double offset_s = 0;
  if (m[8].matched && m[8].str() != "Z") {
    const std::string z = m[8].str();
    const int sign = z[0] == '-' ? -1 : 1;
    const std::string digits = z.substr(1);
    const int oh = std::stoi(digits.substr(0, 2)), om = std::stoi(digits.substr(digits.size() - 2));
    offset_s = sign * (oh * 3600.0 + om * 60.0);
  }
  const double day_s = static_cast<double>(sys_days(date).time_since_epoch().count()) * 86400.0;
  const double fraction = m[7].matched ? std::stod("0" + m[7].str()) : 0;
  return day_s + hours * 3600.0 + minutes * 60.0 + seconds + fraction - offset_s;
}

double ParseSeasonEpoch(const std::string& text) {
  const double epoch_unix_s = ParseIsoUtc(text);
  // 2100-01-01T00:00:00Z: a season starts in a year a gantry can run, and its stamps fit ROS time.
  constexpr double kEarliest = 0, kLatest = 4102444800;
  if (!(epoch_unix_s >= kEarliest && epoch_unix_s < kLatest)) {
    throw std::invalid_argument(fmt::format("'{}' is out of range: a season's epoch is from 1970-01-01T00:00:00Z "
                                            "(the Unix and ROS epoch) to before 2100-01-01T00:00:00Z", text));
  }
  return epoch_unix_s;
}

std::string FormatIsoUtc(double unix_seconds) {
  using namespace std::chrono;
  // Years 0001-9999, what ISO-8601 writes with four digits (a corrupt time_days, NaN too: none).
  if (!(unix_seconds >= -62135596800.0 && unix_seconds < 253402300800.0)) return "";
  const auto ms = static_cast<std::int64_t>(std::llround(unix_seconds * 1000.0));
  const sys_time<milliseconds> t{milliseconds{ms}};
  const auto day_start = floor<days>(t);
  const year_month_day date{day_start};
  const hh_mm_ss<milliseconds> tod{t - day_start};
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z", static_cast<int>(date.year()),
                     static_cast<unsigned>(date.month()), static_cast<unsigned>(date.day()), tod.hours().count(),
                     tod.minutes().count(), tod.seconds().count(), tod.subseconds().count());
}

}  // namespace combmap
